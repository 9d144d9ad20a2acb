"""Deprecated location: :func:`check_number` lives in :mod:`torchgf._checks`; re-exported here so
that code written against this path still imports."""

from torchgf._checks import check_number

__all__ = ["check_number"]
