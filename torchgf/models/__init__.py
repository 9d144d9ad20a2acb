"""The papers' models, composed of torchgf.nn modules."""

from torchgf.models.body_schema import BodySchema, PeripersonalReading

__all__ = ["BodySchema", "PeripersonalReading"]
