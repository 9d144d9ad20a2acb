"""The JACO arm and the body schema on every device this machine has (the `device` fixture of
conftest.py): the same numbers as on the CPU. (The nn modules' device cases are in their own test
files, with the same fixture.)

Each case builds a module and its inputs on a device and returns its outputs. The reference is
the same case built on the CPU (from the same seed): the device's outputs, moved to the CPU, must
agree with it; every output, parameter and buffer must live on the device; the state_dict must
carry the module to the CPU and give the same outputs there; ``.to(device)`` of a CPU-built
module must give them too.

On a machine without an accelerator the device cases are skipped, not passed: ``pytest --device cuda``
is the check to run where a GPU is lent. The cases themselves run on the CPU here (finite
outputs), so that a case broken by a change fails before anyone lends a GPU.
"""

from __future__ import annotations

import copy

import pytest
import torch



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

    return modules, run


def _body_schema(device):
    from torchgf.models import BodySchema, ReadoutSettings

    torch.manual_seed(0)
    model = BodySchema(3, 12, 16, n_motor_units=10, readout=ReadoutSettings(mask_sigma_px=3.0), device=device)
    angle = torch.tensor([30.0, 60.0])
    target = torch.tensor([[4.0, 5.0], [10.0, 7.0]])
    touch = torch.tensor([[0.0, 0.5, 0.0], [0.0, 0.0, 0.0]])

    def run(m, dev):  # orientation_rad is NaN by design below the proximity floor (the untrained model's case)
        return tuple(m(angle.to(dev), target.to(dev), touch.to(dev)))[:4]
    return model, run


def _jaco_arm(device):
    from torchgf.robots import JacoArm

    arm = JacoArm(device=device)
    q = torch.rand(3, 6, generator=_gen(1)) - 0.5

    def run(m, dev):
        return m.taxels(q.to(dev)), m.skin_pose(q.to(dev))
    return arm, run


CASES = {
    "jaco_arm": _jaco_arm,
    "body_schema": _body_schema,
}


def _assert_same(outputs, reference, device):
    got, want = _flat(outputs), _flat(reference)
    assert len(got) == len(want) > 0
    for g, w in zip(got, want):
        assert g.device.type == torch.device(device).type, f"an output is on {g.device}, not {device}"
        torch.testing.assert_close(g.detach().cpu(), w.detach().cpu(), rtol=1e-4, atol=1e-5, equal_nan=True)


@pytest.mark.parametrize("case", sorted(CASES))
def test_module_gives_the_cpu_numbers_on_the_device(case, device):
    if device.type == "cpu":
        pytest.skip("the reference is the CPU: on the CPU it would be compared with itself")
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
    assert outputs and all(torch.isfinite(t.float()).all() for t in outputs)
