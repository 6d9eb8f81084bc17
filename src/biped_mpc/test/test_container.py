"""controller_container's choice of nodes from its command line (biped_mpc.container.node_names)."""

import pytest
from biped_mpc.container import node_names
from biped_mpc.params import CONTROLLER_NODES


def test_default_is_the_whole_controller() -> None:
    assert node_names([]) == CONTROLLER_NODES == ("estimator_node", "mpc_node", "lowlevel_node")
    assert node_names(["lowlevel_node", "estimator_node"]) == ("estimator_node", "lowlevel_node")


def test_named_nodes_are_created_in_a_fixed_order() -> None:
    assert node_names(["lowlevel_node", "mpc_node", "estimator_node"]) == CONTROLLER_NODES


@pytest.mark.parametrize("argv", [["sim_node"], ["estimator_node", "estimator_node"], ["--estimator"]])
def test_unknown_or_repeated_node_is_a_clear_error(argv: list[str]) -> None:
    with pytest.raises(ValueError, match="controller_container"):
        node_names(argv)
