"""Generic behaviour nodes (wait, for-each, blackboard conditions, log) and the node base class."""
