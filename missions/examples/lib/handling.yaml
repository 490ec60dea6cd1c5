# A subtree library (no tree of its own): missions include it to reuse pick_and_place.
subtrees:
  pick_and_place:
    sequence:
      name: Pick and place
      children:
        - check: {name: Has a target, key: target, op: "!=", value: null}
        - eternal_guard:
            key: cell_clear
            child: {wait: {name: Approach, seconds: 0.1}}
        - retry:
            attempts: 2
            child:
              timeout: {seconds: 1.0, child: {wait: {name: Grasp, seconds: 0.06}}}
        - wait: {name: Place, seconds: 0.08}
        - log: {message: placed}
