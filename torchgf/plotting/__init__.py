"""Figures: functions that take results and return matplotlib figures (imports matplotlib)."""
