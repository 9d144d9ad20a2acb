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
        # in 2 of 68 runs here, the first collection left the figure alive with only the members of
        # its own cycle referring to it (so nothing outside held it afterwards): collect again; a
        # figure kept by a registry stays alive through every collection
        for _ in range(3):
            gc.collect()
            if ref() is None:
                break
        assert ref() is None, "a figure outlived its last reference"
        print("ok")
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]
    assert (tmp_path / "curves.png").stat().st_size > 1000 and (tmp_path / "gates.png").stat().st_size > 1000


def test_cue_combination_figure_has_a_row_per_coding_and_the_points():
    import math

    from torchgf.plotting import gating

    def point(tactile, light, region, learned, ml, best):
        return {"tactile": tactile, "light": light, "region": region, "learned_share": learned, "ml_share": ml,
                "best_share": best, "mse_learned_m2": 0.02, "bound_m2": 0.01}

    points = [point("egocentric", 1.0, "open", 1.0, 0.76, 1.0), point("egocentric", 0.05, "border", 0.4, 0.5, 0.75),
              point("allocentric", 1.0, "open", math.nan, 0.7, 1.0)]
    fig = gating.cue_combination(points, title="t")
    axes = fig.get_axes()
    assert len(axes) == 4  # (share, error) for each of the two codings, in the points' order
    assert "egocentric" in axes[0].get_title() and "allocentric" in axes[2].get_title()
    # the egocentric share panel: its two learned points and two best-share crosses (legend proxies are empty)
    drawn = [c.get_offsets() for c in axes[0].collections if len(c.get_offsets())]
    assert sorted(map(tuple, (xy for o in drawn for xy in o.tolist()))) == [(0.5, 0.4), (0.5, 0.75), (0.76, 1.0), (0.76, 1.0)]
    # a NaN share (both gates shut) is left out of the share panel, kept in the error panel
    assert sum(len(c.get_offsets()) for c in axes[2].collections) == 1  # the cross only
    assert sum(len(c.get_offsets()) for c in axes[3].collections) == 1
    err = [c.get_offsets().tolist() for c in axes[3].collections if len(c.get_offsets())][0][0]
    assert err == [math.sqrt(0.01), math.sqrt(0.02)]
