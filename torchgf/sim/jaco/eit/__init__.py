"""The EIT skin's sheet model (pyeit, imported only to build it); the skin itself is
:class:`torchgf.sim.jaco.eit_skin.EITSkin`."""
