"""Keeping freed memory in the process: the CPU-side cost of large, short-lived tensors.

A dense gain field of 100 x 16 -> 19200 has a 117 MiB weight, and every backward pass returns a
gradient of that size; the body-schema learners allocate and free temporaries of megabytes at
every step. glibc's allocator serves such a block with ``mmap`` and returns it to the kernel with
``munmap`` when the tensor is freed, so the next step's block is made of fresh pages, and the page
faults that fill them (about 30 ms per 117 MiB on these machines) can cost as much as the
arithmetic. :func:`retain_freed_memory` tells glibc to keep freed blocks in the heap for reuse
instead: the same effect as the ``MALLOC_MMAP_MAX_=0 MALLOC_TRIM_THRESHOLD_=...`` environment
variables, or as preloading jemalloc/tcmalloc (PyTorch's CPU performance guide), but switchable at
run time.

It changes the whole process's allocator (every library's allocations, not only torch's), and the
process then keeps the memory it has freed (its resident size does not shrink back to what is
live). That is why importing torchgf never calls it: the experiment runner calls it for a run
(``retain_freed_memory=true`` in the run config, the default), a training script or benchmark
may call it at its top.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform

# mallopt parameters (glibc malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
# glibc's defaults, restored by retain_freed_memory(False).
_DEFAULT_MMAP_MAX = 65536
_DEFAULT_TRIM_THRESHOLD = 128 * 1024
_INT_MAX = 2**31 - 1


def _glibc():
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    name = ctypes.util.find_library("c") or "libc.so.6"
    try:
        libc = ctypes.CDLL(name)
    except OSError:  # pragma: no cover - a Linux without a loadable libc
        return None
    return libc if hasattr(libc, "mallopt") else None


def retain_freed_memory(enabled: bool = True) -> bool:
    """Make freed memory stay in the process for reuse (glibc only), or restore glibc's defaults.

    With ``enabled=True`` large blocks come from the heap instead of fresh ``mmap`` regions
    (``M_MMAP_MAX = 0``) and freed memory is not trimmed back to the kernel
    (``M_TRIM_THRESHOLD`` = 2 GiB - 1), so a gradient of the same size as the last ones reuses
    their pages without page faults, after the first few steps (up to 4 measured here: a freed
    block that newer small allocations follow in the heap is reused once enough blocks of its
    size exist).
    With ``enabled=False`` glibc's defaults (65536 mmaps, a 128 KiB trim threshold) are set
    again; memory already held stays held until it can be trimmed.

    Args:
        enabled: keep freed memory (True) or restore the defaults (False).
    Returns:
        True when the setting was applied; False where the C library is not glibc (macOS,
        Windows, musl), where this does nothing.
    """
    if not isinstance(enabled, bool):
        raise TypeError(f"enabled must be a bool, got {enabled!r}")
    libc = _glibc()
    if libc is None:
        return False
    mmap_max = 0 if enabled else _DEFAULT_MMAP_MAX
    trim = _INT_MAX if enabled else _DEFAULT_TRIM_THRESHOLD
    ok = libc.mallopt(ctypes.c_int(_M_MMAP_MAX), ctypes.c_int(mmap_max))
    ok &= libc.mallopt(ctypes.c_int(_M_TRIM_THRESHOLD), ctypes.c_int(trim))
    return bool(ok)
