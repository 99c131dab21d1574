"""hilbench.nodes: the bench's VCU, gateway and SBW/plant nodes, the recorder, the launcher."""

from hilbench.nodes.base import Node, NodeStats
from hilbench.nodes.gateway import GatewayNode
from hilbench.nodes.launcher import (
    ROLES,
    BenchContext,
    BenchResult,
    Sidecar,
    resolve_interface,
    run_bench,
)
from hilbench.nodes.plant import PlantNode
from hilbench.nodes.recorder import Recorder
from hilbench.nodes.runtime import make_node, run_node
from hilbench.nodes.vcu import VcuNode

__all__ = [
    "ROLES",
    "BenchContext",
    "BenchResult",
    "GatewayNode",
    "Node",
    "NodeStats",
    "PlantNode",
    "Recorder",
    "Sidecar",
    "VcuNode",
    "make_node",
    "resolve_interface",
    "run_bench",
    "run_node",
]
