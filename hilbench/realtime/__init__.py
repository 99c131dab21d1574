"""hilbench.realtime: the stall probe and the attribution of realtime deadline misses.

Imports the standard library only (the probe processes start from here).
"""

from hilbench.realtime.attribution import Attribution, Gap, Miss, attribute, classify

__all__ = ["Attribution", "Gap", "Miss", "attribute", "classify"]
