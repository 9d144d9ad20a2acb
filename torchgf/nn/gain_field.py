"""``GainField``: the gain-field (sigma-pi) layer of Pugach et al. 2019, eq. (1)."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from torchgf._checks import MAX_CODE_UNITS, MAX_GAIN_FIELD_WEIGHTS, check_size

from torchgf.functional.gain_field import (
    gain_field,
    gain_field_diagonal,
    gain_field_factored,
    gain_field_in_place_grad,
    gain_field_sparse,
)

MODES = ("full", "sparse", "factored", "diagonal")


def _save_bilinear_layout(module: "GainField", state_dict, prefix: str, local_metadata) -> None:
    """State-dict hook: ``weight_ijk (in1, in2, out)`` is saved as ``weight (out, in1, in2)``."""
    if module.mode not in ("full", "sparse"):
        return
    ours = [k for k in state_dict if k.startswith(prefix) and "." not in k[len(prefix):]]
    values = {k: state_dict.pop(k) for k in ours}
    for key, value in values.items():
        if key == prefix + "weight_ijk":
            state_dict[prefix + "weight"] = value.permute(2, 0, 1)
        else:
            state_dict[key] = value


def _load_bilinear_layout(module: "GainField", state_dict, prefix: str, local_metadata, strict, missing_keys,
                          unexpected_keys, error_msgs) -> None:
    """Load hook: ``weight (out, in1, in2)`` (this layer's or nn.Bilinear's) becomes ``weight_ijk``."""
    key = prefix + "weight"
    if module.mode not in ("full", "sparse") or key not in state_dict:
        return
    weight = state_dict.pop(key)
    expected = (module.out_features, module.in1_features, module.in2_features)
    if tuple(weight.shape) != expected:
        error_msgs.append(f"size mismatch for {key}: the checkpoint's weight has shape {tuple(weight.shape)}, "
                          f"this GainField's is (out, in1, in2) = {expected}")
        weight = module.weight_ijk.detach().permute(2, 0, 1)
    state_dict[prefix + "weight_ijk"] = weight.permute(1, 2, 0)


class GainField(nn.Module):
    r"""The gain-field layer: :math:`Z_k = \sum_i \sum_j W_{ijk} X_i Y_j + b_k` (eq. 1).

    Each output unit sums the products of every pair of input units, the multiplicative binding
    of two neural fields (e.g. a population-coded joint angle X and a tactile vector Y) that
    gain-field neurons of the parietal cortex compute.

    Args:
        in1_features: size of each first input sample, :math:`n_X`.
        in2_features: size of each second input sample, :math:`n_Y`.
        out_features: size of each output sample, :math:`n_Z`.
        bias: if False, the layer learns no additive bias. Default True.
        mode: how ``W`` is held and applied:

            - ``"full"``: the dense tensor, one outer product then one GEMM;
            - ``"sparse"``: the same dense tensor (same ``state_dict``), reading only the slices
              ``W[:, i, j]`` with a non-zero product ``X_i Y_j``: for a one-hot or mostly zero
              Y (touch) and a population code X truncated to few units;
            - ``"factored"``: ``W_ijk = sum_f U_if V_jf O_kf`` with ``rank`` factors
              (Memisevic's factored gating): ``(in1 + in2 + out) * rank`` weights;
            - ``"diagonal"``: the term-by-term product ``X_i Y_i`` (needs in1 == in2),
              ``W`` of shape ``(out, in1)``.
        rank: the number of factors F, required for ``mode="factored"`` only.
        accumulate_grad_in_place: ``"full"`` only: when ``weight_ijk.grad`` already holds a
            tensor (``optimizer.zero_grad(set_to_none=False)``), backward adds the weight's
            gradient into it in place instead of allocating a new one
            (:func:`torchgf.functional.gain_field_in_place_grad`; hooks on the weight then see no
            gradient). Default False: autograd as usual.

    Shape:
        - Input1: :math:`(B, n_X)` or :math:`(n_X)`; Input2: :math:`(B, n_Y)` or :math:`(n_Y)`;
        - Output: :math:`(B, n_Z)` or :math:`(n_Z)`.

    Attributes:
        weight_ijk: ``"full"``/``"sparse"``: the parameter, :math:`W_{ijk}` of shape
            ``(in1, in2, out)``, contiguous: each ``(i, j)`` slice is one contiguous row (the
            sparse path gathers rows), and ``parameters_to_vector`` can flatten it.
        weight: ``"full"``/``"sparse"``: ``(out, in1, in2)``, torch.nn.Bilinear's layout, a view
            of ``weight_ijk``; the ``state_dict`` holds it under ``weight`` (weights copy both ways
            with nn.Bilinear); ``"diagonal"``: the parameter ``(out, in1)``; ``"factored"``: None.
            Initialised from :math:`\mathcal{U}(-k, k)`, :math:`k = 1/\sqrt{n_X}`, as nn.Bilinear.
        factor_in1, factor_in2, factor_out: ``"factored"`` only: U ``(in1, F)``, V ``(in2, F)``,
            O ``(out, F)``, from :math:`\mathcal{U}(-1/\sqrt{d}, 1/\sqrt{d})` with d = in1, in2, F.
        bias: ``(out,)``, from :math:`\mathcal{U}(-k, k)`.

    Examples:
        >>> layer = GainField(100, 16, 19200)
        >>> z = layer(torch.rand(8, 100), torch.rand(8, 16))
        >>> z.shape
        torch.Size([8, 19200])
    """

    def __init__(self, in1_features: int, in2_features: int, out_features: int, bias: bool = True, *,
                 mode: str = "full", rank: int | None = None, accumulate_grad_in_place: bool = False,
                 device=None, dtype=None) -> None:
        factory_kwargs = {"device": device, "dtype": dtype}
        super().__init__()
        for name, value in (("in1_features", in1_features), ("in2_features", in2_features), ("out_features", out_features)):
            check_size(value, name, MAX_GAIN_FIELD_WEIGHTS)
        if not isinstance(bias, bool):
            raise TypeError(f"bias must be a bool, got {bias!r} (a {type(bias).__name__})")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if mode == "factored":
            if rank is None:
                raise ValueError("mode='factored' needs rank, a positive int, got None")
            check_size(rank, "rank", MAX_CODE_UNITS)
        elif rank is not None:
            raise ValueError(f"rank is only used by mode='factored', got rank={rank!r} with mode={mode!r}")
        if mode == "diagonal" and in1_features != in2_features:
            raise ValueError(f"mode='diagonal' needs in1_features == in2_features, got {in1_features} and {in2_features}")
        if not isinstance(accumulate_grad_in_place, bool):
            raise TypeError(f"accumulate_grad_in_place must be a bool, got {accumulate_grad_in_place!r}")
        n_weights = in1_features * (in2_features if mode != "diagonal" else 1) * out_features
        if mode != "factored" and n_weights > MAX_GAIN_FIELD_WEIGHTS:
            raise ValueError(f"in1_features x in2_features x out_features = {n_weights} weights is over the limit of "
                             f"{MAX_GAIN_FIELD_WEIGHTS} (4 GiB in float32; the limit keeps memory bounded): use "
                             f"mode='factored' or smaller sizes")
        if accumulate_grad_in_place and mode != "full":
            raise ValueError(f"accumulate_grad_in_place is only used by mode='full', got mode={mode!r}")
        self.in1_features = in1_features
        self.in2_features = in2_features
        self.out_features = out_features
        self.mode = mode
        self.rank = rank
        self.accumulate_grad_in_place = accumulate_grad_in_place

        if mode in ("full", "sparse"):
            self.weight_ijk = nn.Parameter(torch.empty(in1_features, in2_features, out_features, **factory_kwargs))
            self.register_state_dict_post_hook(_save_bilinear_layout)
            self.register_load_state_dict_pre_hook(_load_bilinear_layout)
        elif mode == "diagonal":
            self.weight = nn.Parameter(torch.empty(out_features, in1_features, **factory_kwargs))
        else:
            self.register_parameter("weight", None)
            self.factor_in1 = nn.Parameter(torch.empty(in1_features, rank, **factory_kwargs))
            self.factor_in2 = nn.Parameter(torch.empty(in2_features, rank, **factory_kwargs))
            self.factor_out = nn.Parameter(torch.empty(out_features, rank, **factory_kwargs))
        if bias:
            self.bias = nn.Parameter(torch.empty(out_features, **factory_kwargs))
        else:
            self.register_parameter("bias", None)
        self.reset_parameters()

    @property
    def weight(self) -> Tensor | None:
        params = self._parameters
        if "weight_ijk" in params:
            return params["weight_ijk"].permute(2, 0, 1)
        if "weight" in params:
            return params["weight"]
        raise AttributeError("weight")  # (during __init__, before the mode's parameter exists)

    def reset_parameters(self) -> None:
        bound = 1 / math.sqrt(self.in1_features)
        if self.mode == "factored":
            for p, d in ((self.factor_in1, self.in1_features), (self.factor_in2, self.in2_features), (self.factor_out, self.rank)):
                nn.init.uniform_(p, -1 / math.sqrt(d), 1 / math.sqrt(d))
        else:
            nn.init.uniform_(self.weight_ijk if self.mode in ("full", "sparse") else self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, input1: Tensor, input2: Tensor) -> Tensor:
        if self.mode == "full":
            if self.accumulate_grad_in_place:
                return gain_field_in_place_grad(input1, input2, self.weight_ijk, self.bias)
            return gain_field(input1, input2, self.weight_ijk.permute(2, 0, 1), self.bias)
        if self.mode == "sparse":
            return gain_field_sparse(input1, input2, self.weight_ijk.permute(2, 0, 1), self.bias)
        if self.mode == "factored":
            return gain_field_factored(input1, input2, self.factor_in1, self.factor_in2, self.factor_out, self.bias)
        return gain_field_diagonal(input1, input2, self.weight, self.bias)

    def weight_rows(self) -> Tensor:
        """``"full"``/``"sparse"``: the weight as rows ``(in1*in2, out)``, row ``i*in2 + j`` =
        ``W[:, i, j]``: a view of ``weight_ijk`` (writing into it writes the weight), the layout
        of the GEMM and of the closed-form learning rule (:class:`torchgf.nn.GoSignalSGD`)."""
        if self.mode not in ("full", "sparse"):
            raise ValueError(f"weight_rows() needs mode 'full' or 'sparse', this layer's is {self.mode!r}")
        return self.weight_ijk.view(self.in1_features * self.in2_features, self.out_features)

    def dense_weight(self) -> Tensor:
        """The equivalent dense ``W`` of shape ``(out, in1, in2)`` for every mode (a new tensor
        for ``"factored"`` and ``"diagonal"``; the view :attr:`weight` otherwise)."""
        if self.mode in ("full", "sparse"):
            return self.weight
        if self.mode == "factored":
            return torch.einsum("if,jf,kf->kij", self.factor_in1, self.factor_in2, self.factor_out)
        return torch.diag_embed(self.weight)  # (out, n) -> (out, n, n), W_kii = w_ki

    def extra_repr(self) -> str:
        s = (f"in1_features={self.in1_features}, in2_features={self.in2_features}, "
             f"out_features={self.out_features}, bias={self.bias is not None}, mode={self.mode!r}")
        if self.rank is not None:
            s += f", rank={self.rank}"
        if self.accumulate_grad_in_place:
            s += ", accumulate_grad_in_place=True"
        return s
