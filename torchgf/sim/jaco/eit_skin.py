"""The EIT skin: the paper's conductive sheet read by electrical impedance tomography (Pugach et al.
2019, 2.1.1: a 250 x 320 mm fabric, 16 electrodes on its perimeter, contacts localised at 40 Hz).

The sheet is the skin sleeve cut open along its seam at the back of the arm (``phi = pi``) and
laid flat (:mod:`torchgf.sim.jaco.eit.sheet`): sheet coordinates ``x = radius * phi`` around the arm
and ``y = s`` along it. A reading, for a batch of events, each with N contacts:

1. **contact -> conductivity change**: a contact at ``(s, phi)`` with ``pressure`` in [0, 1]
   raises the sheet's conductivity (the fabric's resistance falls under pressure) by the relative
   change ``dsigma = contrast * pressure * exp(-d^2 / (2 contact_radius^2))`` at distance ``d``
   on the sheet (``sigma = 1 + dsigma``, the empty sheet's being 1), averaged over each triangle
   (3-point rule); several contacts combine by their maximum;
2. **forward model, linearised** about the empty sheet in the log-conductivity: the 208
   adjacent-drive / adjacent-measurement voltages ``v = v0 + S log(1 + dsigma)`` (``S`` =
   dV/dsigma = dV/dlog(sigma) at sigma = 1, from pyeit's FEM), plus Gaussian noise of
   ``noise_std * rms(v0)`` on every voltage. The voltages respond to a rise sub-linearly; against
   pyeit's full FEM solve of 20 random full presses (contrast 1, default mesh) the voltage
   change's relative error is 2.5 % on average (at most 9 %) this way, 23 % (at most 41 %) when
   linear in ``dsigma`` (the tests measure it on their mesh);
3. **reconstruction**: one-step Gauss-Newton difference imaging, ``image = H (v - v0)``,
   ``H = (S^T S + regularisation * diag(S^T S)^prior_exponent)^-1 S^T`` (pyeit's JAC, Kotre's
   prior): the reconstructed log-conductivity change on every triangle, ``(B, E)``;
4. **cell readings**: the image averaged over each cell of a ``rows x columns`` grid on the
   sheet (area-weighted), divided by the value a full press on that cell's centre gives, clipped
   to [0, 1]: ``(B, T)``, ``T = rows * columns``, cell ``t = row * columns + column``, rows along
   the arm from the shoulder end, columns around it from the seam: exactly the taxel skin's layout
   (:func:`torchgf.robots.sleeve.taxel_surface_coordinates`);
5. **decoded contact**: the centroid, in mm on the sheet, of the image's part above half its
   maximum (the paper's skin localises a contact);
6. **tactile vector**, the body schema's touch input in place of the taxel activations, by
   ``readout``: ``"localised"`` (default) puts the cell readings' maximum (the press's amplitude)
   on the decoded contact, split bilinearly over the (up to) four cells around it; ``"cells"`` is
   the cell readings themselves. Why: on the 8 x 12 grid the image of a press spreads over 14
   cells (84 % of the activity off the pressed one), so the cells readout's press-to-tactile
   matrix is ill-conditioned (condition number 136, the taxel skin's 3) and the least-squares HE
   that go-signal SGD learns weighs the taught presses by -2.6 to 3.9 in the all-taxels body
   schema, separate blobs; the localised readout's matrix has condition number 1.6.

Every step after the mesh is batched torch arithmetic. A no-contact reading is the noise alone,
``cells = clamp(A n)`` with ``n ~ N(0, sigma_v^2 I)``: each cell's standard deviation is known
exactly (:attr:`EITSkin.no_contact_std`), and the default :attr:`EITSkin.touch_threshold` is the
smallest threshold whose union bound on the chance that any cell of a no-contact reading exceeds
it is ``false_touch_rate`` (1 %); the localised readout's maximum is at most the cells' (the
bilinear weights sum to 1), so the bound holds for it too.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf._checks import check_finite, check_floating, check_tensor
from torchgf.robots.sleeve import Sleeve
from torchgf.sim.jaco.eit import sheet
from torchgf.sim.jaco.skin import SleeveSkin

__all__ = ["EITReading", "EITSkin", "READOUTS"]

READOUTS = ("localised", "cells")


#: The most electrodes on the sheet (the protocol's measurements grow as their square).
MAX_ELECTRODES = 64
#: Elements per m^2 at a mesh size of 1 m: distmesh's near-equilateral triangles of side h cover
#: about 2 / (sqrt(3) h^2) of them per unit area, and the mesh is a little finer at the corners.
MESH_ELEMENTS_PER_AREA = 2.3
#: The most elements of the sheet's mesh: pyeit's distmesh and the dense (measurements x elements)
#: Jacobian and reconstruction matrix grow faster than the element count (the default mesh has about 1 300).
MAX_MESH_ELEMENTS = 20000


class EITReading(NamedTuple):
    """One batch of EIT skin readings: ``voltages (B, M)`` (M = 208 for 16 electrodes, unit
    current, in the units of the empty sheet's voltages), ``image (B, E)`` the reconstructed
    log-conductivity change per triangle, ``tactile (B, T)`` in [0, 1], ``location_mm (B, 2)`` the
    decoded contact ``(x around the arm, y along it)`` in mm on the sheet (NaN where the image
    has no positive part)."""

    voltages: Tensor
    image: Tensor
    tactile: Tensor
    location_mm: Tensor


class EITSkin(SleeveSkin):
    """The skin sleeve as one EIT sheet: contacts on the sleeve -> a tactile vector ``(B, T)``.

    Args:
        sleeve: the :class:`~torchgf.robots.sleeve.Sleeve`: the tactile grid (default 8 x 12, the
            taxel skin's layout, so the body schema keeps its size) and the sheet, ``2 pi radius``
            x ``length`` (default the JACO's: a 250 mm sheet wrapped once, 320 mm long).
        electrodes: on the sheet's perimeter, equally spaced (the paper's sheet: 16).
        mesh_size: the triangles' target edge length, m (12 mm: about 660 nodes and 1200 triangles;
            the localisation error is the same with 8 or 16 mm triangles, so it is the
            reconstruction's, not the mesh's, and the 8 mm contact bump still spans a few triangles).
        contact_radius: the standard deviation of a contact's conductivity bump on the sheet, m
            (8 mm: the patch ``sqrt(2 R d)`` of the world's 30 mm target pressed 1 mm into it).
        contrast: the relative conductivity rise under a full press (1: doubled; an assumption, the
            paper does not give it; together with ``noise_std`` it sets the signal-to-noise ratio).
        noise_std: the measurement noise on each voltage, relative to the rms of the empty sheet's
            voltages (1e-3: a 60 dB signal-to-noise ratio, common for EIT acquisition systems). Not
            the taxel skin's activation units: the tactile vector's noise follows from it through
            the reconstruction (:attr:`no_contact_std`); above about 0.02 (other settings at their
            defaults) no threshold separates a touch from noise and the skin is refused.
        regularisation, prior_exponent: the Gauss-Newton step's ``lambda`` and Kotre's ``p``
            (0.01 and 0.5: at the default noise, ``p = 0.5`` localises two to four times better
            than 0.2 or 1; over ``lambda`` 1e-3..1e-1 the mean error changes by about 1.5 mm while a
            smaller ``lambda`` amplifies the noise: the touch threshold is 0.05 at 0.01, 0.09 at 1e-3).
        touch_threshold: a tactile value above it is a touch; None: from the noise level, see
            ``false_touch_rate``.
        false_touch_rate: the default threshold's bound on the no-contact false-touch rate.
        tolerance, full_depth: the contact model of :func:`torchgf.sim.jaco.skin.contact_pressure`, m.
        rate_hz: the read-out rate (the paper's: 40 Hz).
        seed: the noise generator's seed.
        readout: ``"localised"`` or ``"cells"``, how the image becomes the tactile vector (step 6).
        cache_dir: where the sheet model is cached (None: ``$XDG_CACHE_HOME/torchgf/eit`` or
            ``~/.cache/torchgf/eit``).

    Attributes:
        taxel_s, taxel_phi: ``(T,)`` the cells' centres on the sleeve (m, rad).
        sensitivity: ``(M, E)`` dV/dsigma; reference_voltages: ``(M,)`` v0; reconstruction: ``(E, M)`` H.
        nodes, elements, element_centres: the sheet's mesh, ``(n, 2)`` m, ``(E, 3)`` and ``(E, 2)`` m.
        no_contact_std: ``(T,)`` each cell's standard deviation in a no-contact reading (before clipping).
        touch_threshold: float; voltage_noise_std: the noise's std in voltage units.

    Shape:
        ``sense(s, phi, pressure)``: ``(B, N)`` each (or ``(N,)``: one reading) -> :class:`EITReading`;
        ``from_surface`` / ``read_surface``: the same -> ``(B, T)`` (or ``(T,)``), noise-free / noisy;
        ``forward`` / ``read``: skin-frame ``points (B, N, 3)`` (or ``(N, 3)``) m and ``pressure``.
    """

    def __init__(
        self,
        sleeve: Sleeve = Sleeve(),
        electrodes: int = 16,
        mesh_size: float = 0.012,
        contact_radius: float = 0.008,
        contrast: float = 1.0,
        noise_std: float = 1e-3,
        regularisation: float = 0.01,
        prior_exponent: float = 0.5,
        touch_threshold: float | None = None,
        false_touch_rate: float = 0.01,
        tolerance: float = 1e-3,
        full_depth: float = 1e-3,
        rate_hz: float = 40.0,
        seed: int | None = 0,
        readout: str = "localised",
        cache_dir: str | os.PathLike | None = None,
    ) -> None:
        super().__init__(sleeve, tolerance, full_depth, rate_hz, seed)
        width = 2 * math.pi * self.radius
        positive = {"contact_radius": contact_radius, "contrast": contrast, "regularisation": regularisation}
        for name, value in positive.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r} ({type(value).__name__})")
        for name, value in positive.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not (isinstance(noise_std, (int, float)) and math.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be a finite number >= 0 (relative to the rms voltage), got {noise_std!r}")
        from torchgf._checks import ArgumentTypeError, check_int, check_number

        check_int(electrodes, "electrodes", low=4, high=MAX_ELECTRODES, why="(the Jacobian has electrodes x (electrodes - 3) rows)")
        check_number(mesh_size, "mesh_size (m)", low=0.0, high=min(width, self.length) / 4, low_open=True)
        elements = MESH_ELEMENTS_PER_AREA * width * self.length / mesh_size ** 2
        if elements > MAX_MESH_ELEMENTS:
            smallest = math.sqrt(MESH_ELEMENTS_PER_AREA * width * self.length / MAX_MESH_ELEMENTS)
            raise ValueError(f"mesh_size must be >= {smallest:.4f} m on this {width:.3f} x {self.length:.3f} m sheet (about "
                             f"{elements:.0f} elements; at most {MAX_MESH_ELEMENTS}: pyeit's mesher and the dense Jacobian "
                             f"grow faster than the element count), got {mesh_size!r}")
        for name, value in (("prior_exponent", prior_exponent), ("false_touch_rate", false_touch_rate)):
            check_number(value, name)
        if touch_threshold is not None:
            check_number(touch_threshold, "touch_threshold")
        if not isinstance(readout, str):
            raise ArgumentTypeError(f"readout must be one of {READOUTS}, got {readout!r} ({type(readout).__name__})")
        if not 0 <= prior_exponent <= 1:
            raise ValueError(f"prior_exponent must be in [0, 1], got {prior_exponent!r}")
        if not 0 < false_touch_rate < 1:
            raise ValueError(f"false_touch_rate must be in (0, 1), got {false_touch_rate!r}")
        if touch_threshold is not None and not (math.isfinite(touch_threshold) and 0 <= touch_threshold < 1):
            raise ValueError(f"touch_threshold must be None or in [0, 1), got {touch_threshold!r}")
        if readout not in READOUTS:
            raise ValueError(f"readout must be one of {READOUTS}, got {readout!r}")
        s, phi = self.taxel_s, self.taxel_phi
        self.readout, self.electrodes, self.width = readout, int(electrodes), float(width)
        self.mesh_size, self.contact_radius, self.contrast = float(mesh_size), float(contact_radius), float(contrast)
        self.noise_std, self.regularisation, self.prior_exponent = float(noise_std), float(regularisation), float(prior_exponent)
        self.false_touch_rate = float(false_touch_rate)

        model = sheet.load_sheet_model(self.width, self.length, self.electrodes, self.mesh_size,
                                       self.regularisation, self.prior_exponent, cache_dir)
        nodes, elements = model["nodes"], model["elements"]
        areas = sheet.triangle_areas(nodes, elements)
        centres = nodes[elements].mean(1)
        cell_average = sheet.cell_average_matrix(centres, areas, self.rows, self.columns, self.width, self.length)
        buffers = {
            "nodes": nodes, "elements": elements, "electrode_nodes": model["electrodes"],
            "element_centres": centres, "element_areas": areas,
            "quadrature": sheet.quadrature_points(nodes, elements).reshape(-1, 2).contiguous(),  # (3E, 2) m
            "sensitivity": model["sensitivity"], "reference_voltages": model["reference_voltages"],
            "reconstruction": model["reconstruction"], "cell_average": cell_average,
            "cell_scale": torch.ones(self.num_taxels, dtype=torch.float64),
        }
        for name, value in buffers.items():
            self.register_buffer(name, value)
        self.register_buffer("quadrature_norm2", self.quadrature.pow(2).sum(-1))
        self.voltage_noise_std = self.noise_std * float(model["reference_voltages"].pow(2).mean().sqrt())
        # calibration: a full press on each cell's centre reads 1 there (computed in float64)
        with torch.no_grad():  # each cell centre pressed once: (T, E) images -> (T, T) cell readings
            ones = torch.ones(self.num_taxels, 1, dtype=torch.float64)
            pressed = self.image(self.voltages(self.conductivity_change(s[:, None], phi[:, None], ones), noise=False))
            own = (pressed @ cell_average.T).diagonal()
        if not bool((own > 0).all()):
            raise RuntimeError(f"a press on a cell's centre does not raise that cell's reading: {own.tolist()} (mesh too coarse for the grid?)")
        self.cell_scale = 1.0 / own
        cell_readout = self.cell_scale[:, None] * (cell_average @ model["reconstruction"])  # (T, M)
        self.register_buffer("no_contact_std", self.voltage_noise_std * cell_readout.norm(dim=1))
        self.touch_threshold = (sheet.threshold_for_rate(self.no_contact_std, self.false_touch_rate)
                                if touch_threshold is None else float(touch_threshold))
        if self.touch_threshold >= 1.0:  # the tactile vector is clipped to [0, 1]: no touch could pass
            raise ValueError(
                f"noise_std={self.noise_std} is too high for this sheet: a false-touch rate of {self.false_touch_rate} "
                f"needs a touch threshold of {self.touch_threshold:.3f}, above a full press's reading of 1 "
                f"(lower noise_std, or raise contrast or regularisation)")
        self.to(torch.float32)

    def false_touch_bound(self, threshold: float | None = None) -> float:
        """The union bound on the chance that a no-contact reading has a cell above ``threshold``
        (default :attr:`touch_threshold`)."""
        return sheet.union_bound(self.no_contact_std, self.touch_threshold if threshold is None else float(threshold))

    # ---- sizes and the taxel skin's interface ------------------------------------------------
    @property
    def num_measurements(self) -> int:
        """M, the voltages per frame: ``electrodes * (electrodes - 3)`` (208 for 16)."""
        return self.electrodes * (self.electrodes - 3)

    @property
    def num_elements(self) -> int:
        return int(self.elements.shape[0])

    def sheet_xy(self, s: Tensor, phi: Tensor) -> Tensor:
        """Sleeve coordinates ``s`` m, ``phi`` rad (any shape ``(...)``) -> sheet ``(..., 2)`` m
        (``x = radius * phi`` with phi wrapped to ``[-pi, pi)``, ``y = s``)."""
        wrapped = torch.remainder(phi + math.pi, 2 * math.pi) - math.pi
        return torch.stack([self.radius * wrapped, s], dim=-1)

    # ---- the pipeline, batched ---------------------------------------------------------------
    def conductivity_change(self, s: Tensor, phi: Tensor, pressure: Tensor) -> Tensor:
        """``(B, N)`` contacts -> ``(B, E)`` conductivity change on every triangle (step 1)."""
        contact = self.sheet_xy(s, phi)  # (B, N, 2)
        points = self.quadrature  # (3E, 2): three per triangle
        # |c - q|^2 = |q|^2 + |c|^2 - 2 c.q in one matrix product (a broadcast difference was 10x slower)
        flat = contact.flatten(0, 1)
        d2 = torch.addmm(self.quadrature_norm2 + flat.pow(2).sum(-1, keepdim=True), flat, points.T, alpha=-2.0)
        # floored at exp(-40) = 4e-18 (9 radii away): smaller values are subnormal floats, which made
        # this and the forward product about 10x slower; the floor is below float32's resolution of 1
        exponent = (d2 * (-0.5 / self.contact_radius ** 2)).clamp_(-40.0, 0.0)
        bump = exponent.exp_().view(*contact.shape[:2], -1, 3).mean(-1)  # (B, N, E)
        return self.contrast * (pressure[..., None] * bump).amax(1)

    def voltages(self, conductivity_change: Tensor, noise: bool = True) -> Tensor:
        """``(B, E)`` relative conductivity change -> ``(B, M)`` boundary voltages, linearised in
        the log-conductivity about the empty sheet (step 2)."""
        v = torch.addmm(self.reference_voltages, torch.log1p(conductivity_change), self.sensitivity.T)
        if noise and self.voltage_noise_std > 0:
            n = torch.randn(v.shape, generator=self.generator, dtype=v.dtype)
            v = v + n.to(v.device) * self.voltage_noise_std
        return v

    def image(self, voltages: Tensor) -> Tensor:
        """``(B, M)`` voltages -> ``(B, E)`` reconstructed log-conductivity change (step 3)."""
        return (voltages - self.reference_voltages) @ self.reconstruction.T

    def cells(self, image: Tensor) -> Tensor:
        """``(B, E)`` image -> ``(B, T)`` cell readings in [0, 1] (step 4)."""
        return (image @ self.cell_average.T * self.cell_scale).clamp(0.0, 1.0)

    def locate_mm(self, image: Tensor) -> Tensor:
        """``(B, E)`` image -> ``(B, 2)`` decoded contact in mm on the sheet (step 5)."""
        peak = image.amax(1, keepdim=True)
        weight = (image - 0.5 * peak).clamp_min(0.0) * self.element_areas
        return 1e3 * (weight @ self.element_centres) / weight.sum(1, keepdim=True)

    def cell_weights(self, location_mm: Tensor) -> Tensor:
        """``(B, 2)`` sheet points (x around, y along, mm; NaN: none) -> ``(B, T)`` bilinear weights
        on the cell centres (hat functions one pitch wide, clamped to the outermost centres, so
        each row sums to 1; all 0 where the point is NaN)."""
        pitch_x, pitch_y = 1e3 * self.width / self.columns, 1e3 * self.length / self.rows
        u = ((location_mm[:, 0] + 500.0 * self.width) / pitch_x - 0.5).clamp(0.0, self.columns - 1)
        v = ((location_mm[:, 1] + 500.0 * self.length) / pitch_y - 0.5).clamp(0.0, self.rows - 1)
        grid_u = torch.arange(self.columns, dtype=location_mm.dtype, device=location_mm.device)
        grid_v = torch.arange(self.rows, dtype=location_mm.dtype, device=location_mm.device)
        along = (1.0 - (v[:, None] - grid_v).abs()).clamp_min(0.0)  # (B, rows)
        around = (1.0 - (u[:, None] - grid_u).abs()).clamp_min(0.0)  # (B, columns)
        return (along[:, :, None] * around[:, None, :]).flatten(1).nan_to_num(0.0)

    def tactile(self, image: Tensor, location_mm: Tensor | None = None) -> Tensor:
        """``(B, E)`` image -> ``(B, T)`` tactile vector in [0, 1] by :attr:`readout` (step 6);
        ``location_mm`` ``(B, 2)``: the image's decoded contact, if already computed."""
        cells = self.cells(image)
        if self.readout == "cells":
            return cells
        where = self.locate_mm(image) if location_mm is None else location_mm
        return cells.amax(1, keepdim=True) * self.cell_weights(where)

    def decode(self, voltages: Tensor) -> EITReading:
        """Measured ``voltages (B, M)`` -> the :class:`EITReading` they give (steps 3-5)."""
        check_tensor(voltages, "voltages", ndim=2, last=self.num_measurements, dims=f"(B, M={self.num_measurements})")
        check_floating(voltages, "voltages")
        image = self.image(voltages.to(self.reference_voltages))
        where = self.locate_mm(image)
        return EITReading(voltages, image, self.tactile(image, where), where)

    def sense(self, s: Tensor, phi: Tensor, pressure: Tensor, noise: bool = True) -> EITReading:
        """Contacts at sleeve coordinates ``s`` m, ``phi`` rad with ``pressure`` in [0, 1], each
        ``(B, N)`` (N contacts per reading; pressure 0 pads) or ``(N,)`` (one reading, then every
        output has no batch dimension) -> :class:`EITReading`, with the noise unless ``noise=False``."""
        for name, value in (("s", s), ("phi", phi), ("pressure", pressure)):
            check_tensor(value, name, ndim=(1, 2), dims="(B, N) or (N,)")
            check_floating(value, name)
            check_finite(value, name)
        if not (s.shape == phi.shape == pressure.shape):
            raise ValueError(f"s, phi, pressure must have one shape, got {tuple(s.shape)}, {tuple(phi.shape)}, {tuple(pressure.shape)}")
        if pressure.numel() and not bool(((pressure >= 0) & (pressure <= 1)).all()):
            raise ValueError(f"pressure must be in [0, 1], got values in [{float(pressure.min())}, {float(pressure.max())}]")
        unbatched = s.ndim == 1
        like = self.reference_voltages
        s, phi, pressure = (x.to(like)[None] if unbatched else x.to(like) for x in (s, phi, pressure))
        if s.shape[1] == 0:
            change = torch.zeros(s.shape[0], self.num_elements, dtype=like.dtype, device=like.device)
        else:
            change = self.conductivity_change(s, phi, pressure)
        voltages = self.voltages(change, noise=noise)
        image = self.image(voltages)
        where = self.locate_mm(image)
        reading = EITReading(voltages, image, self.tactile(image, where), where)
        return EITReading(*(x[0] for x in reading)) if unbatched else reading

    def from_surface(self, s: Tensor, phi: Tensor, pressure: Tensor) -> Tensor:
        """The noise-free tactile vector ``(B, T)`` (or ``(T,)``) of :meth:`sense`."""
        return self.sense(s, phi, pressure, noise=False).tactile

    def read_surface(self, s: Tensor, phi: Tensor, pressure: Tensor) -> Tensor:
        """One noisy tactile reading ``(B, T)`` (or ``(T,)``) of :meth:`sense`."""
        return self.sense(s, phi, pressure, noise=True).tactile

    def _points(self, points: Tensor, pressure: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        check_tensor(points, "points", ndim=(2, 3), last=3, dims="(B, N, 3) or (N, 3)")
        check_floating(points, "points")
        check_finite(points, "points")
        check_tensor(pressure, "pressure", ndim=points.ndim - 1, dims=f"{tuple(points.shape[:-1])}")
        if pressure.shape != points.shape[:-1]:
            raise ValueError(f"pressure must have shape {tuple(points.shape[:-1])}, got {tuple(pressure.shape)}")
        return points[..., 2], torch.atan2(points[..., 0], points[..., 1]), pressure

    def forward(self, points: Tensor, pressure: Tensor) -> Tensor:
        """Noise-free tactile vector from skin-frame contact ``points (B, N, 3)`` (or ``(N, 3)``)
        m with ``pressure (B, N)`` (or ``(N,)``) -> ``(B, T)`` (or ``(T,)``)."""
        return self.from_surface(*self._points(points, pressure))

    def read(self, points: Tensor, pressure: Tensor) -> Tensor:
        """:meth:`forward` with the measurement noise."""
        return self.read_surface(*self._points(points, pressure))

    def _contacts(self, contacts: list[tuple[float, float, float]]) -> tuple[Tensor, Tensor, Tensor]:
        table = torch.tensor(contacts, dtype=torch.float64).reshape(-1, 3)
        return table[:, 0], table[:, 1], table[:, 2]

    def from_contacts(self, contacts: list[tuple[float, float, float]]) -> Tensor:
        """Noise-free ``(T,)`` from one reading's contacts ``[(s m, phi rad, pressure), ...]``."""
        return self.from_surface(*self._contacts(contacts))

    def read_contacts(self, contacts: list[tuple[float, float, float]]) -> Tensor:
        """One noisy reading ``(T,)`` from ``[(s m, phi rad, pressure), ...]`` (the world's skin tick)."""
        return self.read_surface(*self._contacts(contacts))

    def extra_repr(self) -> str:
        return (
            f"rows={self.rows}, columns={self.columns}, radius={self.radius:.4f}, length={self.length}, "
            f"electrodes={self.electrodes}, mesh_size={self.mesh_size}, elements={self.num_elements}, "
            f"contact_radius={self.contact_radius}, contrast={self.contrast}, noise_std={self.noise_std}, "
            f"regularisation={self.regularisation}, prior_exponent={self.prior_exponent}, "
            f"touch_threshold={self.touch_threshold:.4f}, rate_hz={self.rate_hz}, readout={self.readout!r}"
        )
