"""hilbench.nodes: the bench's VCU, gateway and SBW/plant nodes, the recorder, the launcher."""

from hilbench.nodes.base import Node, NodeStats
from hilbench.nodes.gateway import GatewayNode
from hilbench.nodes.launcher import (
    ROLES,
    BenchContext,
    BenchResult,
    Sidecar,
    make_node,
    node_stats,
    resolve_interface,
    run_bench,
)
from hilbench.nodes.plant import PlantNode
from hilbench.nodes.recorder import Recorder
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
    "node_stats",
    "resolve_interface",
    "run_bench",
]
