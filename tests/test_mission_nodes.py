"""The node base class: validated parameters, blackboard ports and clear misuse errors."""

from __future__ import annotations

import py_trees
import pytest
from arborist.behaviours import Input, Node, Output, Param, Status
from arborist.behaviours.timing import Wait


class Scale(Node):
    """Multiply the input by `factor` into the output."""

    type_name = "scale"
    factor = Param(float, 2.0, minimum=0.0, unit="1")
    value = Input(float, key="raw")
    result = Output(float, key="scaled")

    def update(self) -> Status:
        self.result = self.value * self.factor
        return Status.SUCCESS


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def test_parameters_are_validated_and_readable_as_attributes():
    node = Scale(params={"factor": 3})
    assert node.factor == 3.0 and isinstance(node.factor, float)
    assert node.params == {"factor": 3.0} and node.keys == {"value": "raw", "result": "scaled"}
    with pytest.raises(ValueError, match=r"node 'scale' \(scale\): parameter 'factor': must be >="):
        Scale(params={"factor": -1})
    with pytest.raises(ValueError, match="unknown parameter"):
        Scale(params={"fctor": 1})
    with pytest.raises(ValueError, match="missing parameter 'seconds'"):
        Wait()


def test_ports_read_and_write_the_renamed_blackboard_keys():
    node = Scale(params={"factor": 0.5}, keys={"value": "mass_g", "result": "half_g"})
    writer = py_trees.blackboard.Client(name="test")
    writer.register_key("mass_g", access=py_trees.common.Access.WRITE)
    writer.register_key("half_g", access=py_trees.common.Access.READ)
    writer.set("mass_g", 40.0)
    node.tick_once()
    assert node.status is Status.SUCCESS and writer.get("half_g") == 20.0


def test_misuse_errors_name_the_node_and_key():
    node = Scale(name="halver")
    with pytest.raises(KeyError, match="node 'halver' \\(scale\\): blackboard key 'raw'"):
        _ = node.value
    with pytest.raises(AttributeError, match="blackboard input"):
        node.value = 1.0
    with pytest.raises(AttributeError, match="read-only"):
        node.factor = 1.0
    with pytest.raises(RuntimeError, match="has no context"):
        _ = node.context


def test_port_values_are_type_checked_at_the_blackboard_edge():
    node = Scale(name="halver")
    writer = py_trees.blackboard.Client(name="test")
    writer.register_key("raw", access=py_trees.common.Access.WRITE)
    writer.set("raw", "heavy")
    with pytest.raises(
        TypeError, match="blackboard key 'raw' \\(port 'value'\\): expected a number"
    ):
        node.tick_once()
    with pytest.raises(TypeError, match="blackboard key 'scaled'"):
        node.result = [1.0]
