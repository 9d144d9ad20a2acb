"""torchgf.allocator: freed memory kept in the process, measured by the page faults of reuse."""

import json
import platform
import subprocess
import sys

import pytest

from torchgf.allocator import retain_freed_memory

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"

# Minor page faults of allocating, filling and freeing a 64 MiB tensor 6 times, after 4 warm-up
# rounds (above glibc's largest mmap threshold, 32 MiB: a fresh mapping each time by default; with
# freed memory kept, a freed block is reused once the heap holds blocks of its size, which took up
# to 4 rounds in a long-running process), in a fresh process (the test session's own allocator
# state is not the question), with glibc's defaults and then with freed memory kept.
PROBE = """
import json, resource, sys
import torch
from torchgf.allocator import retain_freed_memory

def faults(rounds=6, warm_up=4, n=64 * 2**20 // 4):
    for _ in range(warm_up):
        torch.ones(n).sum()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(rounds):
        torch.ones(n).sum()
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

default = faults()
applied = retain_freed_memory(True)
print(json.dumps({"default": default, "applied": applied, "retained": faults()}))
"""


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_retained_memory_is_reused_without_page_faults():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["applied"] is True
    # 6 rounds of 64 MiB in 4 KiB pages is 98 304 faults if nothing is reused
    assert got["default"] > 6 * 4096, got
    assert got["retained"] < 0.1 * got["default"], got


def test_the_setting_must_be_a_bool():
    with pytest.raises(TypeError, match="enabled must be a bool"):
        retain_freed_memory(1)
