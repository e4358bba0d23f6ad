"""Small numba-jitted kernels on plain floats and arrays, each citing its thesis equation.

No pandas and no classes with behaviour here: the friendly API in :mod:`aocs` sits above.
"""
