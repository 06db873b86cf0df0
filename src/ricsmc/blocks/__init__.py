"""Compiled building blocks: the lowest floor of the package.

Plain numba functions that several rooms share: the run metrics accumulated inside the compiled loop
(:mod:`ricsmc.blocks.metrics_kernel`) and the reference prefilter recurrence (:mod:`ricsmc.blocks.prefilter`).
They import only numpy, numba and the standard library, so :mod:`ricsmc.sim`, :mod:`ricsmc.synthesis` and
:mod:`ricsmc.metrics` all import them from below (the layering is checked by ``make lint``, docs/architecture.md).
None of them is cached on disk: the generated kernel modules of :mod:`ricsmc._jit` inline them and are cached.
"""
