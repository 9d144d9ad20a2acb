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
    torch.empty(n).fill_(1.0)  # allocated, touched and freed
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    torch.empty(n).fill_(2.0)  # the same size again
    print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
""")

PAGES = 128 * 2**20 // 4096  # fresh pages of a 128 MiB block


def _faults(mode: str) -> tuple[list[str], int]:
    out = subprocess.run([sys.executable, "-c", _PROBE, mode], capture_output=True, text=True, check=True)
    lines = out.stdout.split()
    return lines[:-1], int(lines[-1])


@glibc_only
def test_default_allocator_faults_a_freed_block_back_in():
    _, faults = _faults("default")
    assert faults > PAGES // 2  # the reference: glibc unmaps the block, its pages come back fresh


@glibc_only
def test_retained_memory_is_reused_without_page_faults():
    applied, faults = _faults("retained")
    assert applied == ["True"]
    assert faults < PAGES // 20


@glibc_only
def test_disabling_restores_the_default_behaviour():
    applied, faults = _faults("restored")
    assert applied == ["True", "True"]
    assert faults > PAGES // 2


def test_rejects_a_non_bool():
    with pytest.raises(TypeError, match="enabled must be a bool"):
        retain_freed_memory("yes")
