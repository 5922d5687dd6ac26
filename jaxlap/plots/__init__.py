"""Matplotlib figures for reports (imports matplotlib; not imported by `jaxlap` itself)."""
