"""torchgf.allocator: freed memory kept in the process, measured by the page faults of reuse."""

import platform
import resource

import pytest
import torch

from torchgf.allocator import retain_freed_memory

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"


def _faults_of_reuse(rounds: int = 6, mib: int = 64) -> int:
    """Minor page faults of allocating, filling and freeing a ``mib`` MiB tensor ``rounds`` times,
    after one warm-up round (above glibc's largest mmap threshold, 32 MiB, a fresh mapping each
    time by default)."""
    n = mib * 2**20 // 4
    torch.ones(n).sum()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(rounds):
        torch.ones(n).sum()
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_retained_memory_is_reused_without_page_faults():
    try:
        assert retain_freed_memory(False) is True  # glibc's defaults
        default = _faults_of_reuse()
        assert retain_freed_memory(True) is True
        retained = _faults_of_reuse()
    finally:
        retain_freed_memory(True)  # what every experiment run sets (the runner's default)
    # 6 rounds of 64 MiB in 4 KiB pages is 98 304 faults if nothing is reused
    assert default > 6 * 4096, default
    assert retained < 0.1 * default, (retained, default)


def test_the_setting_must_be_a_bool():
    with pytest.raises(TypeError, match="enabled must be a bool"):
        retain_freed_memory(1)
