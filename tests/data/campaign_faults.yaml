# The campaign tests' fault mix: many slips (retried, so the sort still succeeds) and a lost
# device in about a third of the runs (the run ends as an error: the injected failure rate).
faults:
  - {kind: slip, probability: 0.3}
  - {kind: lose_device, probability: 0.3, at_s: [1, 5]}
