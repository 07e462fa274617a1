"""Whether this machine can build the fused CPU kernels (sb3_mpac.common.cpu_kernels): a C++ compiler
and ninja. Without them MPAC falls back to eager PyTorch with a warning, and the tests that need the
kernels themselves are skipped (named as such) instead of failing."""

import os
import shutil

import pytest
from torch.utils.cpp_extension import is_ninja_available

HAS_CPU_TOOLCHAIN = shutil.which(os.environ.get("CXX", "c++")) is not None and is_ninja_available()

needs_cpu_toolchain = pytest.mark.skipif(
    not HAS_CPU_TOOLCHAIN, reason="needs a C++ compiler and ninja to build the fused CPU kernels"
)
