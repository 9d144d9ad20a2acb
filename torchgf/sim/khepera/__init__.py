"""The Khepera of Strösslin et al. 2002 in its arena, in PyBullet (imports pybullet on first use):
the world (:class:`~torchgf.sim.khepera.world.KheperaWorld`), its scenes, the random exploration
walk, and what it returns at a step."""

from torchgf._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(__name__, {
    "world": "KheperaWorld WORLD_VERSION", "observation": "KheperaObservation",
    "random_streams": "STREAMS stream_seeds", "scenes": "SCENES build_scene", "exploration": "RandomExploration",
})
