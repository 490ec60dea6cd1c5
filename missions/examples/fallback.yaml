# Selectors, parallels and status converters: the first branch fails on purpose, the fallback
# runs two waits side by side, and a counter node comes from the plugin folder next to this file.
name: fallback
device: mock
rate_hz: 20
timeout_s: 10
plugins: plugins
tree:
  sequence:
    - selector:
        name: Try the fast way first
        children:
          - fail: {reason: fast way blocked}
          - parallel:
              policy: success_on_all
              children:
                - wait: {seconds: 0.2}
                - wait: {seconds: 0.3}
    - count: {output: visits}
    - count: {output: visits}
    - check: {key: visits, op: "==", value: 2}
    - failure_is_success: {child: {check: {key: visits, op: ">", value: 5}}}
