"""hilbench: a hardware-in-the-loop steering bench over CAN (Luan et al. 2020, UM-AMPC)."""

__version__ = "0.1.0"
__all__ = ["__version__"]
