"""The artificial skin: contacts on the sleeve -> taxel activations (Pugach et al. 2019, 2.1.1).

The paper's skin is a 250 x 320 mm conductive fabric read by electrical impedance tomography at
40 Hz: a press is localised on the sheet as a blurred spot. Here a contact at a point of the
sleeve, with a pressure in [0, 1], activates the taxels around it with a Gaussian of the distance
measured on the sleeve's surface (along the arm, and around it on the arc), ``spread_taxels``
taxel pitches wide in each grid direction; several contacts combine by their maximum; sensor
noise is added and the reading clipped to [0, 1]. The taxel grid is
:func:`torchgf.robots.jaco.taxel_grid`'s (taxel ``t = row * columns + column``).

Coordinates: points in the skin frame (metres; z along the arm, the sleeve of radius ``r`` around
it), or surface coordinates ``(s, phi)``: ``s`` along z (m), ``phi`` around z from +y toward +x (rad).
"""

from __future__ import annotations

import math
from statistics import NormalDist

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_number, check_tensor
from torchgf.robots.sleeve import Sleeve, taxel_surface_coordinates


def surface_coordinates(points: Tensor) -> tuple[Tensor, Tensor]:
    """Skin-frame points ``(..., 3)`` m -> their sleeve coordinates ``(s (...,) m, phi (...,) rad)``:
    ``s`` = z, ``phi = atan2(x, y)`` in ``(-pi, pi]``."""
    check_tensor(points, "points", last=3, dims="(..., 3)")
    check_floating(points, "points")
    return points[..., 2], torch.atan2(points[..., 0], points[..., 1])


NOISE_FREE_TOUCH_THRESHOLD = 0.05  # activation: a neighbour two taxel pitches from a press reads exp(-8) = 3e-4


def noise_touch_threshold(noise_std: float, num_taxels: int, false_touch_rate: float = 0.01,
                          floor: float = NOISE_FREE_TOUCH_THRESHOLD) -> float:
    """The activation above which a reading is a touch, so that a reading without contact (each
    of the ``num_taxels`` activations ``max(0, N(0, noise_std))``) fires it at most at
    ``false_touch_rate``: ``P(max_t a_t > theta) = 1 - Phi(theta / std)^T``, so
    ``theta = std * Phi^-1((1 - rate)^(1/T))``, and at least ``floor``."""
    if not 0 < false_touch_rate < 1:
        raise ValueError(f"false_touch_rate must lie in (0, 1), got {false_touch_rate}")
    if noise_std == 0:
        return float(floor)
    z = NormalDist().inv_cdf((1.0 - false_touch_rate) ** (1.0 / num_taxels))
    return max(float(floor), float(noise_std) * z)


def contact_pressure(distance: Tensor | float, tolerance: float = 1e-3, full_depth: float = 1e-3) -> Tensor | float:
    """The pressure of a contact from the signed distance between the object and the skin
    (m, negative when they interpenetrate): 0 beyond ``tolerance``, rising linearly to 1 at
    ``full_depth`` of penetration (so a resting, just-touching object reads
    ``tolerance / (tolerance + full_depth)``, 0.5 by default). ``(N,) -> (N,)`` in [0, 1], or a
    float -> a float."""
    if not tolerance >= 0 or not full_depth > 0:
        raise ValueError(f"tolerance must be >= 0 m and full_depth > 0 m, got {tolerance}, {full_depth}")
    pressure = (tolerance - distance) / (tolerance + full_depth)
    if isinstance(pressure, Tensor):
        return pressure.clamp(0.0, 1.0)
    return min(1.0, max(0.0, pressure))


def taxel_activations(
    contact_s: Tensor,
    contact_phi: Tensor,
    pressure: Tensor,
    taxel_s: Tensor,
    taxel_phi: Tensor,
    *,
    radius: float,
    sigma_along: float,
    sigma_around: float,
) -> Tensor:
    """The activation of every taxel by a set of contacts on the sleeve.

    ``a_t = max_n pressure_n exp(-((s_n - s_t)^2 / sigma_along^2 + (r dphi_nt)^2 / sigma_around^2) / 2)``
    with ``dphi`` wrapped to ``(-pi, pi]`` (the sleeve is closed around the arm).

    Args:
        contact_s, contact_phi, pressure: ``(N,)`` the contacts' sleeve coordinates (m, rad) and
            pressures in [0, 1] (N may be 0: no contact, all zeros).
        taxel_s, taxel_phi: ``(T,)`` the taxels' coordinates.
        radius: the sleeve's, m. sigma_along, sigma_around: the spread along the arm and on the arc
            around it, m.

    Returns:
        ``(T,)`` activations in [0, 1].
    """
    for name, value in (("contact_s", contact_s), ("contact_phi", contact_phi), ("pressure", pressure)):
        check_tensor(value, name, ndim=1, dims="(N,)")
    if not (contact_s.shape == contact_phi.shape == pressure.shape):
        raise ValueError(f"contact_s, contact_phi, pressure must have one shape (N,), got {tuple(contact_s.shape)}, {tuple(contact_phi.shape)}, {tuple(pressure.shape)}")
    if not sigma_along > 0 or not sigma_around > 0:
        raise ValueError(f"sigma_along and sigma_around must be > 0 m, got {sigma_along}, {sigma_around}")
    if contact_s.numel() == 0:
        return torch.zeros_like(taxel_s)
    along = (contact_s[:, None] - taxel_s) / sigma_along
    around = (torch.remainder(contact_phi[:, None] - taxel_phi + math.pi, 2 * math.pi) - math.pi) * (radius / sigma_around)
    weight = torch.exp(-0.5 * (along * along + around * around))
    return (pressure[:, None] * weight).amax(dim=0)


class SleeveSkin(nn.Module):
    """What every skin of the sleeve shares (the taxel skin, the EIT sheet): a ``rows x columns``
    grid of cells on the sleeve (:func:`torchgf.robots.sleeve.taxel_surface_coordinates`), the
    contact model, the read-out rate and the noise generator. A subclass turns contacts into the
    tactile vector ``(T,)`` (``read_contacts``).

    Args:
        sleeve: the :class:`~torchgf.robots.sleeve.Sleeve` (its grid, radius and length);
        tolerance, full_depth: the contact model of :func:`contact_pressure`, m; rate_hz: the
        read-out rate; seed: the noise generator's seed (None: unseeded).

    Attributes:
        taxel_s, taxel_phi: ``(T,)`` buffers, the cells' centres on the sleeve (m, rad).
    """

    def __init__(self, sleeve: Sleeve, tolerance: float, full_depth: float, rate_hz: float, seed: int | None) -> None:
        super().__init__()
        if not isinstance(sleeve, Sleeve):
            raise TypeError(f"sleeve must be a torchgf.robots.sleeve.Sleeve (e.g. Sleeve(rows=8, columns=12)), got {sleeve!r}")
        from torchgf._checks import MAX_TAXELS, check_int

        check_number(rate_hz, "rate_hz (Hz)", low=0.0, high=1e6, low_open=True)
        check_number(tolerance, "tolerance (m)", low=0.0, high=1.0)
        check_number(full_depth, "full_depth (m)", low=0.0, high=1.0, low_open=True)
        if seed is not None:
            check_int(seed, "seed", low=0)
        if sleeve.rows * sleeve.columns > MAX_TAXELS:
            raise ValueError(f"the sleeve's rows x columns must be <= {MAX_TAXELS} taxels (per-taxel tensors stay "
                             f"bounded), got {sleeve.rows} x {sleeve.columns}")
        contact_pressure(torch.zeros(1), tolerance, full_depth)  # validates the contact model
        s, phi = taxel_surface_coordinates(sleeve.rows, sleeve.columns, sleeve.length)
        self.sleeve = sleeve
        self.rows, self.columns = sleeve.rows, sleeve.columns
        self.radius, self.length = float(sleeve.radius), float(sleeve.length)
        self.tolerance, self.full_depth, self.rate_hz = float(tolerance), float(full_depth), float(rate_hz)
        self.register_buffer("taxel_s", s)
        self.register_buffer("taxel_phi", phi)
        self.seed = seed
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(int(seed))

    @property
    def num_taxels(self) -> int:
        """T, the tactile vector's length (``rows * columns``)."""
        return self.rows * self.columns

    @property
    def period_s(self) -> float:
        """Seconds between two read-outs."""
        return 1.0 / self.rate_hz

    def visible_from_front(self, tolerance_rad: float = 1e-6) -> Tensor:
        """``(T,)`` bool: cells on the front half of the sleeve (``|phi| <= pi/2``, the side the
        camera looks at, edges included)."""
        return self.taxel_phi.abs() <= math.pi / 2 + tolerance_rad

    def pressure(self, distance: Tensor | float) -> Tensor | float:
        """Contact signed distances ``(N,)`` m (or one float) -> pressures in [0, 1]
        (:func:`contact_pressure`)."""
        return contact_pressure(distance, self.tolerance, self.full_depth)


class Skin(SleeveSkin):
    """The skin sleeve's taxels, read at ``rate_hz``: contacts -> ``(T,)`` activations.

    Args:
        sleeve: the :class:`~torchgf.robots.sleeve.Sleeve` (default the JACO's upper arm: 250 mm
            around, 320 mm long, 8 x 12 taxels).
        spread_taxels: the pressure's Gaussian spread, in taxel pitches along each grid direction
            (0.5: a press on a taxel gives its neighbours along the arm exp(-2) = 0.14).
        noise_std: the sensor noise, the standard deviation of Gaussian noise added to each
            activation before clipping to [0, 1] (0: noise-free).
        tolerance, full_depth: the contact model of :func:`contact_pressure`, metres.
        rate_hz: the read-out rate (the paper's skin: 40 Hz); the world samples the skin at it.
        seed: the noise generator's seed.

    Attributes:
        taxel_s, taxel_phi: ``(T,)`` buffers, the taxels' sleeve coordinates (m, rad).

    Shape:
        ``forward(points (N, 3) skin frame m, pressure (N,))`` -> ``(T,)`` noise-free activations;
        ``read(...)`` adds the sensor noise.
    """

    def __init__(
        self,
        sleeve: Sleeve = Sleeve(),
        spread_taxels: float = 0.5,
        noise_std: float = 0.0,
        tolerance: float = 1e-3,
        full_depth: float = 1e-3,
        rate_hz: float = 40.0,
        seed: int | None = 0,
    ) -> None:
        super().__init__(sleeve, tolerance, full_depth, rate_hz, seed)
        check_number(spread_taxels, "spread_taxels (taxel pitches)", low=0.0, high=1e3, low_open=True)
        check_number(noise_std, "noise_std", low=0.0, high=1e3)
        self.spread_taxels, self.noise_std = float(spread_taxels), float(noise_std)
        self.sigma_along = self.spread_taxels * self.length / self.rows
        self.sigma_around = self.spread_taxels * 2 * math.pi * self.radius / self.columns
        self.float()  # the taxels' coordinates in float32, the readings' dtype
        self._taxels: list[tuple[float, float]] | None = None  # (s, phi) as floats, for from_contacts

    def touch_threshold(self, false_touch_rate: float = 0.01) -> float:
        """The activation above which a reading of this skin is a touch: a reading without contact
        exceeds it with probability ``false_touch_rate`` (:func:`noise_touch_threshold`)."""
        return noise_touch_threshold(self.noise_std, self.num_taxels, false_touch_rate)

    def forward(self, points: Tensor, pressure: Tensor) -> Tensor:
        """Noise-free activations ``(T,)`` from contacts at skin-frame ``points (N, 3)`` m with
        ``pressure (N,)`` in [0, 1]."""
        check_tensor(points, "points", ndim=2, last=3, dims="(N, 3)")
        check_finite(points, "points")
        check_tensor(pressure, "pressure", ndim=1, dims="(N,)")
        if pressure.shape[0] != points.shape[0]:
            raise ValueError(f"pressure must have shape (N,) = ({points.shape[0]},), got {tuple(pressure.shape)}")
        s, phi = surface_coordinates(points.to(self.taxel_s))
        return self.from_surface(s, phi, pressure.to(self.taxel_s))

    def from_surface(self, s: Tensor, phi: Tensor, pressure: Tensor) -> Tensor:
        """Noise-free activations ``(T,)`` from contacts given by their sleeve coordinates
        ``s (N,)`` m, ``phi (N,)`` rad and ``pressure (N,)`` in [0, 1]."""
        return taxel_activations(
            s, phi, pressure, self.taxel_s, self.taxel_phi,
            radius=self.radius, sigma_along=self.sigma_along, sigma_around=self.sigma_around,
        )

    def from_contacts(self, contacts: list[tuple[float, float, float]]) -> Tensor:
        """Noise-free activations ``(T,)`` from a few contacts ``[(s m, phi rad, pressure), ...]``.

        The formula of :func:`taxel_activations`, in plain Python floats: a skin tick has one or
        two contacts and 16 taxels, where a dozen tensor operations on such tiny tensors cost
        more than the arithmetic (checked equal to :func:`taxel_activations` in the tests).
        """
        if not contacts:
            return torch.zeros(self.num_taxels)
        if self._taxels is None:
            self._taxels = list(zip(self.taxel_s.tolist(), self.taxel_phi.tolist()))
        along, around = 1.0 / self.sigma_along, self.radius / self.sigma_around
        two_pi, exp = 2 * math.pi, math.exp
        activations = []
        for taxel_s, taxel_phi in self._taxels:
            best = 0.0
            for s, phi, pressure in contacts:
                a = (s - taxel_s) * along
                b = ((phi - taxel_phi + math.pi) % two_pi - math.pi) * around
                best = max(best, pressure * exp(-0.5 * (a * a + b * b)))
            activations.append(best)
        return torch.tensor(activations, dtype=self.taxel_s.dtype)

    def add_noise(self, activations: Tensor) -> Tensor:
        """``(T,)`` in [0, 1] -> ``(T,)``: plus Gaussian noise of ``noise_std``, clipped to [0, 1]."""
        if self.noise_std == 0.0:
            return activations
        noise = torch.randn(activations.shape, generator=self.generator, dtype=activations.dtype) * self.noise_std
        return (activations + noise.to(activations.device)).clamp(0.0, 1.0)

    def read_contacts(self, contacts: list[tuple[float, float, float]]) -> Tensor:
        """One noisy reading ``(T,)`` from ``[(s m, phi rad, pressure), ...]`` (the world's skin tick)."""
        return self.add_noise(self.from_contacts(contacts))

    def read(self, points: Tensor, pressure: Tensor) -> Tensor:
        """One sensor reading: :meth:`forward` plus the sensor noise, ``(T,)`` in [0, 1]."""
        return self.add_noise(self.forward(points, pressure))

    def extra_repr(self) -> str:
        return (
            f"rows={self.rows}, columns={self.columns}, radius={self.radius:.4f}, length={self.length}, "
            f"spread_taxels={self.spread_taxels}, noise_std={self.noise_std}, rate_hz={self.rate_hz}"
        )
