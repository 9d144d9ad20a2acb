"""The figures leave no global state: making and saving them imports no pyplot (so no backend is
selected and no figure stays open in pyplot's manager), and a figure is freed with its last
reference. Run in a fresh interpreter, where nothing else has imported pyplot."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_figures_select_no_backend_and_stay_open_nowhere(tmp_path):
    code = textwrap.dedent(f"""
        import gc, sys, weakref
        import matplotlib
        import torch
        from torchgf.experiments.summarize import plot_summary
        from torchgf.plotting import body_schema, frame_transform, gating, multi_joint, tool_use
        fig = multi_joint.part_learning_curves({{"hand": [(0, 0.1), (10, 0.5)], "forearm": [(0, 0.2), (10, 0.8)]}}, 0.7)
        fig.savefig({str(tmp_path / "curves.png")!r}, dpi=50)
        fig = gating.gate_learning(torch.rand(50), torch.rand(50, 2), torch.rand(50) > 0.5, window=10)
        fig.savefig({str(tmp_path / "gates.png")!r}, dpi=50)
        assert "matplotlib.pyplot" not in sys.modules, "a plotting function imported pyplot"
        assert matplotlib.rcParams._get_backend_or_none() is None, "a plotting module selected a backend"
        ref = weakref.ref(fig)
        del fig
        gc.collect()
        assert ref() is None, "a figure outlived its last reference"
        print("ok")
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]
    assert (tmp_path / "curves.png").stat().st_size > 1000 and (tmp_path / "gates.png").stat().st_size > 1000
