"""What exists only for speed: the compiled kernels and the Delaunay beside the detectors.

Nothing here changes an output beyond rounding: every kernel has a numpy counterpart in
the module that uses it, which stays the readable reference.
"""
