"""OpenCL kernel sources shipped with clrender (kernels/ in the source tree)."""
