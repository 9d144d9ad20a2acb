"""Each default written once: every experiment's composed config (and its debug config) instantiates,
and every constructor argument in a ``_target_`` node that ``configs/experiment/<name>.yaml`` (or the
debug file) does not override equals the constructor signature's default.

Generic over ``EXPERIMENTS``: an experiment whose Config has no ``_target_`` node yet (hand-written
fields) is skipped with the reason, so the test grows as the experiments move to hydra-zen ``builds``.
"""

from __future__ import annotations

import inspect
from typing import Any, Iterator

import pytest
import yaml
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import get_object
from hydra_zen import instantiate
from omegaconf import OmegaConf

from torchgf.experiments import EXPERIMENTS, register_configs
from torchgf.resources import config_dir

PLAIN = (type(None), bool, int, float, str, list, tuple, dict)  # defaults a YAML config can hold


def compose_cfg(overrides):
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict) and node:
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def yaml_overrides(name: str, debug: bool) -> set[str]:
    """The dotted keys (below ``experiment``) that the experiment's YAML (and the debug YAML) set."""
    keys: set[str] = set()
    files = [config_dir() / "experiment" / f"{name}.yaml"] + ([config_dir() / "debug" / f"{name}.yaml"] if debug else [])
    for path in files:
        if not path.is_file():
            continue
        text = path.read_text()
        data = yaml.safe_load(text) or {}
        data.pop("defaults", None)
        if "@package _global_" in text:
            data = data.get("experiment") or {}
        keys |= set(_flat(data))
    return keys


def target_nodes(node: Any, path: tuple[str, ...] = ()) -> Iterator[tuple[tuple[str, ...], dict]]:
    if isinstance(node, dict):
        if "_target_" in node:
            yield path, node
        for key, value in node.items():
            yield from target_nodes(value, path + (str(key),))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from target_nodes(value, path + (str(i),))


def _plain(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _overridden(dotted: str, overrides: set[str]) -> bool:
    return any(dotted == o or dotted.startswith(o + ".") or o.startswith(dotted + ".") for o in overrides)


CASES = [pytest.param(name, debug, id=f"{name}{'-debug' if debug else ''}")
         for name in EXPERIMENTS for debug in (False, True)]


def _compose(name: str, debug: bool):
    has_debug = (config_dir() / "debug" / f"{name}.yaml").is_file()
    if debug and not has_debug:
        pytest.skip(f"no configs/debug/{name}.yaml")
    return compose_cfg([f"experiment={name}"] + ([f"debug={name}"] if debug else []))


@pytest.mark.parametrize("name,debug", CASES)
def test_every_experiment_config_composes_and_instantiates(name, debug):
    cfg = _compose(name, debug)
    experiment = OmegaConf.to_container(cfg.experiment, resolve=True)
    OmegaConf.to_object(cfg.experiment)  # the structured schema accepts it
    nodes = list(target_nodes(experiment))
    tops = [p for p, _ in nodes if not any(p[:k] in {q for q, _ in nodes} for k in range(len(p)))]
    for path in tops:  # nested nodes are built by their parent
        built = instantiate(OmegaConf.select(cfg.experiment, ".".join(path)))
        assert built is not None, f"experiment.{'.'.join(path)} instantiated to None"


def default_mismatches(experiment: dict, overrides: set[str], name: str) -> tuple[int, list[str]]:
    """(arguments compared, one line per argument that differs from its constructor's default)."""
    checked, mismatches = 0, []
    for path, node in target_nodes(experiment):
        target = get_object(node["_target_"])
        parameters = inspect.signature(target).parameters
        takes_kwargs = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
        for key, value in node.items():
            if key.startswith("_") and key.endswith("_"):
                continue  # _target_, _partial_, _convert_, ...
            dotted = ".".join(path + (key,))
            parameter = parameters.get(key)
            if parameter is None:
                if not takes_kwargs:
                    mismatches.append(f"experiment.{dotted}: {node['_target_']} has no argument {key!r}")
                continue
            if parameter.default is inspect.Parameter.empty or _overridden(dotted, overrides):
                continue
            if isinstance(value, dict) and "_target_" in value:
                continue  # a nested node: checked on its own
            if not isinstance(parameter.default, PLAIN):
                continue  # an object default (a dtype, a callable) has no YAML form to compare
            checked += 1
            if _plain(value) != _plain(parameter.default):
                mismatches.append(f"experiment.{dotted} = {value!r}, but {node['_target_']}'s default is "
                                  f"{parameter.default!r} (set it in configs/experiment/{name}.yaml or change the default)")
    return checked, mismatches


@pytest.mark.parametrize("name,debug", CASES)
def test_arguments_not_overridden_are_the_constructor_defaults(name, debug):
    cfg = _compose(name, debug)
    experiment = OmegaConf.to_container(cfg.experiment, resolve=True)
    if not list(target_nodes(experiment)):
        pytest.skip(f"experiment {name}'s Config has no _target_ node yet (its defaults are hand-written fields)")
    checked, mismatches = default_mismatches(experiment, yaml_overrides(name, debug), name)
    assert not mismatches, "\n".join(mismatches)
    assert checked > 0, f"no constructor argument of {name}'s nodes was compared"


def test_the_default_check_finds_a_value_set_outside_the_yaml():
    experiment = OmegaConf.to_container(_compose("frame_transform", False).experiment, resolve=True)
    checked, mismatches = default_mismatches(experiment, set(), "frame_transform")  # as if the YAML were empty
    assert checked > 5 and len(mismatches) == 1 and mismatches[0].startswith("experiment.optimizer.lr = 2.0, but torch.optim.sgd.SGD")
    experiment["layer"]["no_such_argument"] = 1
    assert any("has no argument 'no_such_argument'" in m for m in default_mismatches(experiment, set(), "x")[1])


def test_yaml_overrides_are_read_from_the_files():
    assert "optimizer.lr" in yaml_overrides("frame_transform", debug=False)
    debug = yaml_overrides("frame_transform", debug=True)
    assert {"optimizer.lr", "n_retina", "epochs"} <= debug
    assert _overridden("optimizer.lr", {"optimizer"}) and not _overridden("optimizer.lr", {"optim"})


def test_the_composed_config_shows_every_constructor_argument_that_runs():
    # what `torchgf --cfg job experiment=frame_transform` prints: each argument of each node
    from torchgf.nn import GainField, PopulationCode

    shown = OmegaConf.to_container(_compose("frame_transform", False).experiment, resolve=True)
    for node, target, supplied in ((shown["layer"], GainField, {"in1_features", "in2_features", "out_features"}),
                                   (shown["population_code"], PopulationCode, {"n_units", "low", "high", "sigma"}),
                                   (shown["optimizer"], __import__("torch").optim.SGD, {"params"})):
        arguments = set(inspect.signature(target).parameters) - supplied - {"device", "dtype"}
        assert arguments == {k for k in node if not k.startswith("_")}, target.__name__


def test_the_locator_of_a_composed_config_is_the_configured_call_without_hydras_wrapper():
    """``make_locator`` calls the package's locator through a plain partial of the config's
    arguments (Hydra's partial re-authorises every call); the result is that of calling
    ``locate_target`` with those arguments, overrides included, and another target keeps Hydra's."""
    import functools

    import torch

    from torchgf.experiments.jaco_setup import make_locator
    from torchgf.vision.color import locate_target

    cfg = compose_cfg(["experiment=exp1_body_schema", "experiment.vision.subpixel=none",
                       "experiment.vision.smoothing_sigma=1.5"])
    locate = make_locator(cfg.experiment.vision)
    assert type(locate) is functools.partial and locate.func is locate_target
    assert locate.keywords["subpixel"] == "none" and locate.keywords["smoothing_sigma"] == 1.5
    rgb = torch.zeros(120, 160, 3, dtype=torch.uint8)
    rgb[40:52, 90:99] = torch.tensor([220, 20, 25], dtype=torch.uint8)
    got, want = locate(rgb, "red"), locate_target(rgb, "red", subpixel="none", smoothing_sigma=1.5)
    assert bool(got.found.all())
    assert all(torch.equal(a, b) for a, b in zip(got, want))
    other = make_locator(OmegaConf.create({"_target_": "torchgf.vision.color.colour_mask", "_partial_": True}))
    assert type(other) is not functools.partial
