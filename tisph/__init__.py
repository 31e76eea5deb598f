"""tisph: traditional and Riemann-solution-based SPH for shocks, on Taichi (CPU, Vulkan, CUDA).

Importing tisph starts no Taichi runtime: call tisph.backend.init(arch, fp) first (the one ti.init).
"""
__version__ = "0.1.0"
