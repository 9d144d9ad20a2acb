"""The EIT skin's sheet model (pyeit, imported only to build it); the skin itself is
:class:`torchgf.sim.eit_skin.EITSkin`."""
