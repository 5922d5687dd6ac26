"""Keyword options of the public functions, filled in from their signatures (one place for every default)."""

import inspect


def filled_options(function, given, skip: int) -> dict:
    """Every option of `function` after its first `skip` arguments, in signature order, `given` over the defaults.

    Raises:
      ValueError: naming unknown options and the known ones.
    """
    defaults = {n: p.default for n, p in list(inspect.signature(function).parameters.items())[skip:]}
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} of jaxlap.{function.__name__}; it takes {list(defaults)}")
    return defaults | dict(given)
