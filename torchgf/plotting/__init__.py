"""Figures: functions that take results and return matplotlib figures (imports matplotlib).

The figures are made without pyplot (:mod:`torchgf.plotting._canvas`): making one selects no
backend and registers nothing, so there is nothing to close; it is freed with its last reference.
"""
