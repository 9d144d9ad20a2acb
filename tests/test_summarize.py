"""torchgf-summarize over a sweep with bad files: each bad metrics.json is skipped with a warning
naming it, and the rest is summarized (checked against the numbers by hand)."""

import csv
import json

import pytest

from torchgf.experiments.summarize import collect, main, read_metrics

BAD = {
    "truncated": ('{"experiment": "x", "seed": 0, "a": 1', "not valid JSON"),
    "list": ("[1, 2, 3]", "it holds a JSON list, not an object"),
    "nan": ('{"experiment": "x", "seed": 0, "a": NaN}', "it holds NaN"),
    "infinity": ('{"experiment": "x", "seed": 0, "a": {"b": -Infinity}}', "it holds -Infinity"),
    "binary": (b"\xff\xfe\x00", "unreadable"),
}


def make_sweep(root):
    for i, a in enumerate((1.0, 3.0)):
        run = root / f"good{i}"
        run.mkdir(parents=True)
        (run / "metrics.json").write_text(json.dumps({"experiment": "x", "seed": i, "a": a, "n": {"b": 2 * a}}))
    for name, (text, _) in BAD.items():
        run = root / name
        run.mkdir()
        (run / "metrics.json").write_bytes(text if isinstance(text, bytes) else text.encode())


def test_collect_skips_each_bad_file_with_a_warning_naming_it(tmp_path):
    make_sweep(tmp_path)
    with pytest.warns(UserWarning) as caught:
        records = collect(tmp_path)
    assert sorted(r["run"] for r in records) == ["good0", "good1"]
    messages = [str(w.message) for w in caught]
    assert len(messages) == len(BAD)
    for name, (_, reason) in BAD.items():
        assert any(m.startswith(f"skipped {tmp_path / name / 'metrics.json'}: ") and reason in m for m in messages), name


def test_summarize_command_summarizes_the_rest(tmp_path, capsys):
    make_sweep(tmp_path)
    assert main([str(tmp_path)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == len(BAD) and all(line.startswith("torchgf-summarize: warning: skipped ") for line in err)
    rows = {r["metric"]: r for r in csv.DictReader((tmp_path / "summary.csv").open())}
    assert rows["a"]["n"] == "2" and float(rows["a"]["mean"]) == 2.0 and float(rows["n.b"]["max"]) == 6.0


def test_read_metrics_accepts_null_and_refuses_nan(tmp_path):
    path = tmp_path / "metrics.json"
    path.write_text('{"a": null, "b": [1, 2.5]}')
    assert read_metrics(path) == {"a": None, "b": [1, 2.5]}
    path.write_text('{"a": NaN}')
    with pytest.raises(ValueError, match="NaN"):
        read_metrics(path)
