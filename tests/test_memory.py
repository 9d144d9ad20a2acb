"""torchgf.memory.retain_freed_memory: checked against the kernel's page-fault counter.

Each case runs in a fresh interpreter, since the setting is process-wide."""

import platform
import subprocess
import sys
import textwrap

import pytest

from torchgf.memory import retain_freed_memory

glibc_only = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")

_PROBE = textwrap.dedent("""
    import resource, sys, torch
    from torchgf.memory import retain_freed_memory
    mode = sys.argv[1]
    if mode != "default":
        print(retain_freed_memory(True))
    if mode == "restored":
        print(retain_freed_memory(False))
    n = 32 * 2**20  # 128 MiB of float32
    for k in range(8):  # allocated, touched and freed, as a training loop's gradients
        torch.empty(n).fill_(float(k))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for k in range(4):  # the same size again, four more times
        torch.empty(n).fill_(float(k))
    print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
""")

# Fresh pages of a 128 MiB block. The first blocks of a retaining process are fresh too (a freed
# block sits beside newer small allocations until enough blocks of its size exist: up to 3 of
# the first 4 were, in 12 runs measured; none after), so the probe counts the faults of the 9th
# to 12th blocks only: 4 x PAGES with glibc's default.
PAGES = 128 * 2**20 // 4096


def _faults(mode: str) -> tuple[list[str], int]:
    out = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True, check=True)
    lines = out.stdout.split()
    return lines[:-1], int(lines[-1])


@glibc_only
def test_default_allocator_faults_a_freed_block_back_in():
    _, faults = _faults("default")
    assert faults > 3 * PAGES  # the reference: glibc unmaps each block, its pages come back fresh


@glibc_only
def test_retained_memory_is_reused_without_page_faults():
    applied, faults = _faults("retained")
    assert applied == ["True"]
    assert faults < PAGES // 2  # not one block's pages over four blocks


@glibc_only
def test_disabling_restores_the_default_behaviour():
    applied, faults = _faults("restored")
    assert applied == ["True", "True"]
    assert faults > 3 * PAGES


def test_rejects_a_non_bool():
    with pytest.raises(TypeError, match="enabled must be a bool"):
        retain_freed_memory("yes")
