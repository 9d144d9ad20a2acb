"""The papers' models, composed of torchgf.nn modules."""
