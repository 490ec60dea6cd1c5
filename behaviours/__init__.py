"""Generic behaviour nodes and the base classes for writing a node.

Write a node by subclassing `Node` (leaf) or `DecoratorNode` (one child) and declaring `Param`,
`Input` and `Output` attributes; see docs/writing-a-plugin.md. The generic nodes (wait, timeout,
for_each, check, exists, set, log, succeed, fail) register through the `arborist.plugins` entry
point group like any third-party plugin.
"""

from arborist.behaviours.node import DecoratorNode, Node, Status
from arborist.behaviours.params import REQUIRED, Input, Output, Param

__all__ = ["REQUIRED", "DecoratorNode", "Input", "Node", "Output", "Param", "Status"]
