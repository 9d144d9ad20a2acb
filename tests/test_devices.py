"""Every Module on every device this machine has: the same numbers as on the CPU.

Each case builds a module and its inputs on a device and returns its outputs. The reference is
the same case built on the CPU (from the same seed): the device's outputs, moved to the CPU, must
agree with it; every output, parameter and buffer must live on the device; the state_dict must
carry the module to the CPU and give the same outputs there; ``.to(device)`` of a CPU-built
module must give them too.

On a machine without an accelerator every case is skipped, not passed: ``pytest tests/test_devices.py``
is the check to run where a GPU is lent. The cases themselves run on the CPU here (finite
outputs), so that a case broken by a change fails before anyone lends a GPU.
"""

from __future__ import annotations

import copy

import pytest
import torch

from torchgf.nn import (
    GainField,
    GaussianField2d,
    GaussianMask2d,
    GoSignalSGD,
    MeanFieldFilter,
    PopulationCode,
    WinnerTakeAll,
)

# Accelerators only: on the CPU the reference would be compared with itself.
DEVICES = [
    pytest.param("cuda", marks=pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device here")),
    pytest.param("mps", marks=pytest.mark.skipif(not torch.backends.mps.is_available(), reason="no MPS device here")),
]


def _flat(out) -> list[torch.Tensor]:
    if isinstance(out, torch.Tensor):
        return [out]
    if isinstance(out, (tuple, list)):
        return [t for o in out for t in _flat(o)]
    return []


def _gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


# Each case: build(device) -> (module, run); run(module, device) -> outputs. Inputs are drawn on
# the CPU from a fixed seed and moved, so every device sees the same numbers.

def _gain_field(mode):
    def build(device):
        torch.manual_seed(0)
        in2 = 10 if mode == "diagonal" else 4
        layer = GainField(10, in2, 6, mode=mode, rank=3 if mode == "factored" else None).to(device)
        x = PopulationCode(10, 0.0, 1.0, truncate=3.0)(torch.rand(5, generator=_gen(1)))
        y = torch.eye(in2)[torch.randint(in2, (5,), generator=_gen(2))] if mode != "diagonal" else x.flip(1)

        def run(m, dev):
            return m(x.to(dev), y.to(dev))
        return layer, run
    return build


def _gain_field_learning(device):
    torch.manual_seed(0)
    layer = GainField(10, 4, 6, mode="sparse").to(device)
    x = PopulationCode(10, 0.0, 1.0, truncate=3.0)(torch.rand(5, generator=_gen(1)))
    y = torch.eye(4)[torch.randint(4, (5,), generator=_gen(2))]
    target = torch.rand(5, 6, generator=_gen(3))
    go = torch.tensor([1.0, 0.0, 1.0, 1.0, 0.0])

    def run(m, dev):
        m = copy.deepcopy(m)
        error = GoSignalSGD(lr=0.1).step(m, x.to(dev), y.to(dev), target.to(dev), go.to(dev))
        return error, m.weight, m.bias
    return layer, run


def _population_code(device):
    code = PopulationCode(20, low=-1.0, high=1.0).to(device)
    v = torch.rand(7, generator=_gen(1)) * 2 - 1

    def run(m, dev):
        a = m(v.to(dev))
        return a, m.decode(a)
    return code, run


def _fields(device):
    field = torch.rand(2, 12, 16, generator=_gen(1))
    coords = torch.rand(2, 2, generator=_gen(2)) * torch.tensor([16.0, 12.0])
    modules = torch.nn.ModuleDict({"bump": GaussianField2d(12, 16, 2.0), "wta": WinnerTakeAll(),
                                   "soft": WinnerTakeAll("soft", temperature=0.1), "mean": MeanFieldFilter(3),
                                   "mask": GaussianMask2d(3.0)}).to(device)

    def run(m, dev):
        f = field.to(dev)
        return m["bump"](coords.to(dev)), m["wta"](f), m["soft"](f), m["mean"](f), m["mask"](f)
    return modules, run


def _body_schema(device):
    from torchgf.models import BodySchema

    torch.manual_seed(0)
    model = BodySchema(3, 12, 16, n_motor_units=10, mask_sigma_px=3.0, device=device)
    angle = torch.tensor([30.0, 60.0])
    target = torch.tensor([[4.0, 5.0], [10.0, 7.0]])
    touch = torch.tensor([[0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])

    def run(m, dev):
        return tuple(m(angle.to(dev), target.to(dev), touch.to(dev)))
    return model, run


def _jaco_arm(device):
    from torchgf.robots import JacoArm

    arm = JacoArm(device=device)
    q = torch.rand(3, 6, generator=_gen(1)) - 0.5

    def run(m, dev):
        return m.taxels(q.to(dev)), m.skin_pose(q.to(dev))
    return arm, run


class _LocateTarget(torch.nn.Module):
    """kornia's HSV segmentation and winner-take-all, as a module for the harness."""

    def forward(self, rgb):
        from torchgf.vision.color import locate_target

        return locate_target(rgb, "red")


def _colour_target(device):
    rgb = torch.rand(2, 3, 24, 32, generator=_gen(1)) * 0.3
    rgb[0, 0, 5:9, 10:14] = 1.0  # a red blob in the first image only
    return _LocateTarget(), (lambda m, dev: tuple(m(rgb.to(dev))))


CASES = {
    "jaco_arm": _jaco_arm,
    "colour_target": _colour_target,
    "gain_field_full": _gain_field("full"),
    "gain_field_sparse": _gain_field("sparse"),
    "gain_field_factored": _gain_field("factored"),
    "gain_field_diagonal": _gain_field("diagonal"),
    "go_signal_learning": _gain_field_learning,
    "population_code": _population_code,
    "neural_fields": _fields,
    "body_schema": _body_schema,
}


def _assert_same(outputs, reference, device):
    got, want = _flat(outputs), _flat(reference)
    assert len(got) == len(want) > 0
    for g, w in zip(got, want):
        assert g.device.type == torch.device(device).type, f"an output is on {g.device}, not {device}"
        torch.testing.assert_close(g.detach().cpu(), w.detach().cpu(), rtol=1e-4, atol=1e-5, equal_nan=True)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("case", sorted(CASES))
def test_module_gives_the_cpu_numbers_on_the_device(case, device):
    reference_module, run = CASES[case]("cpu")
    reference = run(reference_module, "cpu")
    # built on the device
    module, _ = CASES[case](device)
    for name, t in list(module.named_parameters()) + list(module.named_buffers()):
        assert t.device.type == torch.device(device).type, f"{name} is on {t.device}, not {device}"
    _assert_same(run(module, device), reference, device)
    # its state_dict carries it back to the CPU
    back = CASES[case]("cpu")[0]
    back.load_state_dict({k: v.cpu() for k, v in module.state_dict().items()})
    _assert_same(run(back, "cpu"), reference, "cpu")
    # built on the CPU, then moved
    _assert_same(run(copy.deepcopy(reference_module).to(device), device), reference, device)


@pytest.mark.parametrize("case", sorted(CASES))
def test_case_runs_on_the_cpu(case):
    module, run = CASES[case]("cpu")
    outputs = _flat(run(module, "cpu"))
    assert outputs and all(torch.isfinite(t.float()).all() for t in outputs if case != "colour_target")
