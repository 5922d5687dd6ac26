"""Gradients, batched sweeps, optax optimisation and sensitivity reports (planned).

This package will work on any PyTree -> scalar function (it knows nothing about cars) and may import no other
jaxlap package.
"""
