"""The EIT skin (torchgf.sim.jaco.eit_skin): against pyeit's own FEM solve and reconstruction, the
reciprocity of the 208 voltages, the contact's localisation, the no-contact false-touch rate at the
default threshold, the on-disk cache, and the checks at its entry points.

The skin here has a coarse mesh (30 mm triangles, about 190 of them) built in a temporary cache
directory, so the module's fixture takes a few seconds on a machine with no cache.
"""

from __future__ import annotations

import inspect
import math
import sys
import warnings
from statistics import NormalDist

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import tolerance

pytest.importorskip("pyeit")

from torchgf.robots.jaco import SKIN_RADIUS  # noqa: E402
from torchgf.robots.sleeve import Sleeve  # noqa: E402
from torchgf.sim.jaco.eit import sheet  # noqa: E402
from torchgf.sim.jaco.eit_skin import EITSkin  # noqa: E402

MESH = 0.03  # m: the tests' coarse mesh
GRID = Sleeve(rows=8, columns=2)  # 40 x 125 mm cells, which the coarse mesh resolves (the default 21 mm columns it does not)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("eit_cache")


@pytest.fixture(scope="module")
def skin(cache_dir):
    return EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir).double()


def pyeit_forward(skin):
    import pyeit.eit.protocol
    import pyeit.mesh
    from pyeit.eit.fem import EITForward

    mesh = pyeit.mesh.PyEITMesh(element=skin.elements.numpy(), node=skin.nodes.numpy(), el_pos=skin.electrode_nodes.numpy(), ref_node=0)
    protocol = pyeit.eit.protocol.create(skin.electrodes, dist_exc=1, step_meas=1, parser_meas="std")
    return mesh, protocol, EITForward(mesh, protocol)


def as_matrix(v, n=16):
    """The M adjacent voltages -> ``(n, n)``: row = drive pair (i, i+1), column = measured pair
    (j, j+1), NaN where the pairs share an electrode (written from the protocol's definition)."""
    out = np.full((n, n), np.nan)
    k = 0
    for i in range(n):
        for j in range(n):
            if not ({j, (j + 1) % n} & {i, (i + 1) % n}):
                out[i, j] = v[k]
                k += 1
    assert k == len(v)
    return out


def one_contact(skin, x, y, pressure=1.0):
    """Sheet point(s) (m) -> ``(B, 1)`` s, phi, pressure tensors."""
    x, y = torch.as_tensor(x, dtype=torch.float64).reshape(-1, 1), torch.as_tensor(y, dtype=torch.float64).reshape(-1, 1)
    return y, x / skin.radius, torch.full_like(x, pressure)


class TestAgainstPyeit:
    def test_reference_voltages_are_pyeits_empty_sheet(self, skin):
        _, _, forward = pyeit_forward(skin)
        v0 = forward.solve_eit(np.ones(skin.num_elements))
        assert skin.num_measurements == 208 == v0.shape[0]
        np.testing.assert_allclose(skin.reference_voltages.numpy(), v0, rtol=1e-5, atol=1e-6 * np.abs(v0).max())

    @pytest.mark.parametrize("xy", [(0.0, 0.0), (0.06, 0.1), (-0.1, -0.13), (0.12, -0.155)])
    def test_linearised_forward_against_the_full_fem_solve(self, skin, xy):
        """The voltage change of a full press against pyeit's FEM solve of the same conductivity:
        the skin's log-conductivity linearisation is within 10 % (measured 1-4 % on this mesh),
        closer than the plain linearisation ``v0 + S dsigma`` (10-25 %), and both errors shrink as
        the contrast does (first-order models)."""
        _, _, forward = pyeit_forward(skin)
        v0 = forward.solve_eit(np.ones(skin.num_elements))
        errors = {}
        for contrast in (1.0, 0.1):
            change = contrast / skin.contrast * skin.conductivity_change(*one_contact(skin, *xy))
            full = forward.solve_eit(1.0 + change[0].numpy())
            log_linear = skin.voltages(change, noise=False)[0].numpy()
            linear = (skin.reference_voltages + skin.sensitivity @ change[0]).numpy()
            errors[contrast] = [np.linalg.norm(v - full) / np.linalg.norm(full - v0) for v in (log_linear, linear)]
        assert errors[1.0][0] < 0.1
        assert errors[1.0][0] < errors[1.0][1]
        assert errors[0.1][0] < errors[1.0][0] and errors[0.1][1] < errors[1.0][1]
        assert errors[0.1][0] < 0.02

    def test_image_is_pyeits_jac_solution(self, skin):
        from pyeit.eit.jac import JAC

        mesh, protocol, forward = pyeit_forward(skin)
        solver = JAC(mesh, protocol)
        solver.setup(p=skin.prior_exponent, lamb=skin.regularisation, method="kotre", perm=1.0)
        rng = np.random.default_rng(0)
        perm = 1.0 + (rng.random(skin.num_elements) < 0.05) * rng.random(skin.num_elements)
        v1 = forward.solve_eit(perm)
        expected = np.real(solver.solve(v1, solver.v0))
        got = skin.image(torch.from_numpy(v1)[None])[0].numpy()
        np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-5 * np.abs(expected).max())


class TestReciprocity:
    """Driving pair A and measuring pair B gives the voltage of driving B and measuring A (the
    reciprocity theorem; it holds for any conductivity of the sheet)."""

    def test_pyeit_full_solve_of_a_random_sheet(self, skin):
        _, _, forward = pyeit_forward(skin)
        perm = 1.0 + np.random.default_rng(1).random(skin.num_elements)
        u = as_matrix(forward.solve_eit(perm))
        np.testing.assert_allclose(u, u.T, rtol=1e-9, atol=1e-12)

    def test_skin_voltages_with_contacts(self, skin):
        s, phi, p = one_contact(skin, [0.05, -0.1, 0.0], [0.1, -0.02, 0.15], 0.7)
        for v in skin.voltages(skin.conductivity_change(s, phi, p), noise=False):
            u = as_matrix(v.numpy())
            np.testing.assert_allclose(u, u.T, rtol=1e-6, atol=1e-9)


class TestLocalisation:
    def test_decoded_contact_near_the_true_one_across_the_sheet(self, skin):
        """Contacts on a 7 x 9 grid over the whole sheet, edges included (noise-free): every decoded
        location within the coarse test mesh's triangle size, the mean within half of it."""
        x, y = torch.meshgrid(torch.linspace(-0.115, 0.115, 7, dtype=torch.float64), torch.linspace(-0.15, 0.15, 9, dtype=torch.float64), indexing="ij")
        s, phi, p = one_contact(skin, x.flatten(), y.flatten())
        reading = skin.sense(s, phi, p, noise=False)
        true = 1e3 * torch.stack([x.flatten(), y.flatten()], -1)
        error = (reading.location_mm - true).norm(dim=1)
        assert error.max() < 1e3 * MESH
        assert error.mean() < 0.5e3 * MESH
        # the image's peak triangle is near the contact too (an independent read of the image)
        peak = 1e3 * skin.element_centres[reading.image.argmax(1)]
        assert (peak - true).norm(dim=1).max() < 1.5e3 * MESH

    def test_cell_centre_press_peaks_in_its_own_cell(self, skin):
        s, phi = skin.taxel_s[:, None], skin.taxel_phi[:, None]
        image = skin.sense(s, phi, torch.ones_like(s), noise=False).image
        cells = image @ skin.cell_average.T
        assert cells.argmax(1).tolist() == list(range(skin.num_taxels))

    def test_localised_readout_is_the_decoded_contact_on_the_grid(self, skin):
        """The localised tactile vector: the cells' maximum times bilinear weights at the decoded
        contact, against a naive loop over the four cells around each point."""
        s, phi = skin.taxel_s[:, None], skin.taxel_phi[:, None]
        reading = skin.sense(s, phi, torch.ones_like(s), noise=False)
        pitch_x, pitch_y = 1e3 * skin.width / skin.columns, 1e3 * skin.length / skin.rows
        expected = torch.zeros(skin.num_taxels, skin.num_taxels, dtype=torch.float64)
        for b, (x, y) in enumerate(reading.location_mm.tolist()):
            u = min(max((x + 500 * skin.width) / pitch_x - 0.5, 0.0), skin.columns - 1)
            v = min(max((y + 500 * skin.length) / pitch_y - 0.5, 0.0), skin.rows - 1)
            for r in {math.floor(v), min(math.floor(v) + 1, skin.rows - 1)}:
                for c in {math.floor(u), min(math.floor(u) + 1, skin.columns - 1)}:
                    expected[b, r * skin.columns + c] = (1 - abs(v - r)) * (1 - abs(u - c))
        peak = skin.cells(reading.image).amax(1, keepdim=True)
        torch.testing.assert_close(reading.tactile, peak * expected)
        torch.testing.assert_close(skin.cell_weights(reading.location_mm).sum(1), torch.ones(skin.num_taxels, dtype=torch.float64))
        assert reading.tactile.argmax(1).tolist() == list(range(skin.num_taxels))  # each press on its own cell
        centres = torch.stack([1e3 * skin.radius * skin.taxel_phi, 1e3 * skin.taxel_s], dim=1)
        torch.testing.assert_close(skin.cell_weights(centres), torch.eye(skin.num_taxels, dtype=torch.float64))

    def test_cells_readout_is_the_cell_readings(self, cache_dir, skin):
        cells = EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir, readout="cells").double()
        s, phi = skin.taxel_s[:3, None], skin.taxel_phi[:3, None]
        reading = cells.sense(s, phi, torch.ones_like(s), noise=False)
        torch.testing.assert_close(reading.tactile, skin.cells(reading.image))
        with pytest.raises(ValueError, match="readout must be one of"):
            EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir, readout="peak")

    def test_no_contact_is_silent_and_unlocated(self, skin):
        empty = torch.zeros(3, 0, dtype=torch.float64)
        reading = skin.sense(empty, empty, empty, noise=False)
        assert torch.equal(reading.tactile, torch.zeros(3, skin.num_taxels, dtype=torch.float64))
        assert torch.isnan(reading.location_mm).all()

    def test_pressure_scales_the_conductivity_change(self, skin):
        s, phi, _ = one_contact(skin, 0.02, 0.03)
        full = skin.conductivity_change(s, phi, torch.ones_like(s))
        torch.testing.assert_close(skin.conductivity_change(s, phi, 0.5 * torch.ones_like(s)), 0.5 * full)
        # the image's peak grows with the pressure, as log(1 + dsigma) does
        peaks = [skin.sense(s, phi, p * torch.ones_like(s), noise=False).image.max() for p in (0.25, 0.5, 1.0)]
        assert peaks[0] < peaks[1] < peaks[2]


class TestNoContactStatistics:
    def test_false_touch_rate_at_the_default_threshold(self, skin):
        """20 000 no-contact readings: the share with any cell above the default threshold is at
        most 1 % (the threshold's union bound), and each cell's sampled spread is the analytic one;
        the localised tactile vector, at most the cells' maximum, crosses it no more often."""
        empty = torch.zeros(20000, 0, dtype=torch.float64)
        reading = skin.sense(empty, empty, empty)
        false_touch = (skin.cells(reading.image) > skin.touch_threshold).any(1).double().mean()
        assert false_touch <= 0.01
        assert false_touch > 0.001  # the bound is not vacuous: the threshold is not far too high
        assert skin.readout == "localised"
        assert (reading.tactile > skin.touch_threshold).any(1).double().mean() <= false_touch
        assert skin.false_touch_bound() == pytest.approx(skin.false_touch_rate, rel=1e-6)
        assert false_touch <= skin.false_touch_bound(0.0) and skin.false_touch_bound(1.0) < 1e-9
        raw = reading.image @ skin.cell_average.T * skin.cell_scale
        torch.testing.assert_close(raw.std(0), skin.no_contact_std, rtol=0.03, atol=0.0)

    def test_threshold_against_the_normal_quantile(self):
        normal = NormalDist()
        assert sheet.threshold_for_rate(torch.tensor([0.02]), 0.01) == pytest.approx(0.02 * normal.inv_cdf(1 - 0.01), rel=1e-6)
        # T equal cells: the union bound gives each rate / T
        assert sheet.threshold_for_rate(torch.full((16,), 0.02), 0.01) == pytest.approx(0.02 * normal.inv_cdf(1 - 0.01 / 16), rel=1e-6)
        assert sheet.threshold_for_rate(torch.zeros(4), 0.01) == 0.0

    def test_threshold_follows_the_noise_level(self, cache_dir, skin):
        for noise in (0.0, 0.002, 0.01):
            other = EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir, noise_std=noise)
            assert other.touch_threshold == pytest.approx(skin.touch_threshold * noise / skin.noise_std, rel=1e-4, abs=1e-12)
        assert EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir, touch_threshold=0.2).touch_threshold == 0.2

    def test_seeded_noise(self, cache_dir):
        s, phi, p = (torch.tensor([0.01]), torch.tensor([0.3]), torch.tensor([1.0]))
        a, b = (EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir, seed=3) for _ in range(2))
        torch.testing.assert_close(a.read_surface(s, phi, p), b.read_surface(s, phi, p))
        assert not torch.equal(a.sense(s, phi, p).voltages, a.sense(s, phi, p, noise=False).voltages)


class TestInterface:
    def test_shapes_batched_and_unbatched(self, skin):
        s, phi, p = torch.tensor([0.05, -0.1]), torch.tensor([0.5, -2.0]), torch.tensor([1.0, 0.6])
        single = skin.sense(s, phi, p, noise=False)
        assert single.voltages.shape == (208,) and single.image.shape == (skin.num_elements,)
        assert single.tactile.shape == (16,) and single.location_mm.shape == (2,)
        batched = skin.sense(s[None].expand(3, 2), phi[None].expand(3, 2), p[None].expand(3, 2), noise=False)
        assert batched.tactile.shape == (3, 16) and batched.location_mm.shape == (3, 2)
        torch.testing.assert_close(batched.tactile[1], single.tactile)
        contacts = list(zip(s.tolist(), phi.tolist(), p.tolist()))
        torch.testing.assert_close(skin.from_contacts(contacts), single.tactile)
        assert skin.read_contacts([]).shape == (16,)

    def test_decode_of_measured_voltages_is_the_reading(self, skin):
        s, phi, p = (torch.tensor([[0.05], [-0.1]], dtype=torch.float64), torch.tensor([[0.5], [2.0]], dtype=torch.float64),
                     torch.ones(2, 1, dtype=torch.float64))
        reading = skin.sense(s, phi, p)
        for got, expected in zip(skin.decode(reading.voltages), reading):
            torch.testing.assert_close(got, expected)

    def test_skin_frame_points_are_sleeve_coordinates(self, skin):
        s, phi = torch.tensor([0.05, -0.12], dtype=torch.float64), torch.tensor([0.5, 3.0], dtype=torch.float64)
        points = torch.stack([skin.radius * torch.sin(phi), skin.radius * torch.cos(phi), s], -1)
        p = torch.tensor([1.0, 0.4], dtype=torch.float64)
        torch.testing.assert_close(skin(points, p), skin.from_surface(s, phi, p))
        torch.testing.assert_close(skin(points[None], p[None]), skin.from_surface(s[None], phi[None], p[None]))

    def test_layout_is_the_taxel_skins(self, skin):
        from torchgf.sim.jaco.skin import Skin

        taxels = Skin(GRID)
        torch.testing.assert_close(skin.taxel_s, taxels.taxel_s.double())
        torch.testing.assert_close(skin.taxel_phi, taxels.taxel_phi.double())
        assert torch.equal(skin.visible_from_front(), taxels.visible_from_front())
        assert skin.width == pytest.approx(0.25) and skin.length == pytest.approx(0.32)
        # the defaults: one grid, the sleeve's, for both skins and the arm
        from torchgf.robots.jaco import JacoArm
        from torchgf.robots.sleeve import TAXEL_COLUMNS, TAXEL_ROWS

        for cls in (EITSkin, Skin):
            sleeve = inspect.signature(cls).parameters["sleeve"].default
            assert (sleeve.rows, sleeve.columns) == (TAXEL_ROWS, TAXEL_COLUMNS)
        parameters = inspect.signature(JacoArm).parameters
        assert (parameters["taxel_rows"].default, parameters["taxel_columns"].default) == (TAXEL_ROWS, TAXEL_COLUMNS)

    def test_on_device_and_dtype(self, cache_dir, skin, device, dtype):
        moved = EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir).to(device=device, dtype=dtype)
        s, phi, p = (x.to(device, dtype) for x in one_contact(skin, [0.03, -0.08], [0.1, -0.05]))
        reading = moved.sense(s, phi, p, noise=False)
        assert reading.tactile.device.type == device.type and reading.tactile.dtype == dtype
        expected = skin.sense(*one_contact(skin, [0.03, -0.08], [0.1, -0.05]), noise=False)
        torch.testing.assert_close(reading.tactile.cpu().double(), expected.tactile, **tolerance(dtype))
        assert moved.read_surface(s, phi, p).device.type == device.type



class TestCache:
    def test_round_trip_without_rebuilding(self, cache_dir, skin, monkeypatch):
        def no_build(*args, **kwargs):
            raise AssertionError("the cached sheet model was rebuilt")

        monkeypatch.setattr(sheet, "build_sheet_model", no_build)
        again = EITSkin(GRID, mesh_size=MESH, cache_dir=cache_dir).double()
        for name, value in skin.state_dict().items():
            assert torch.equal(again.state_dict()[name], value), name
        assert not [p for p in cache_dir.iterdir() if p.name.endswith(".tmp")]  # written atomically

    def test_key_covers_every_setting(self):
        base = dict(width=0.25, length=0.32, electrodes=16, mesh_size=0.03, regularisation=0.01, prior_exponent=0.5)
        paths = {sheet.cache_path(sheet.settings_key(**base))}
        for name, value in (("width", 0.2), ("length", 0.3), ("electrodes", 8), ("mesh_size", 0.02),
                            ("regularisation", 0.1), ("prior_exponent", 0.2)):
            paths.add(sheet.cache_path(sheet.settings_key(**{**base, name: value})))
        assert len(paths) == 7

    @pytest.mark.parametrize("damage", ["truncated", "other settings", "not a dict", "bad shapes", "nan", "scaled",
                                        "copied from other settings"])
    def test_unusable_cache_is_rebuilt_with_a_warning(self, tmp_path, cache_dir, damage, monkeypatch):
        key = sheet.settings_key(2 * math.pi * SKIN_RADIUS, 0.32, 16, MESH, 0.01, 0.5)
        good = torch.load(sheet.cache_path(key, cache_dir), weights_only=True)
        path = sheet.cache_path(key, tmp_path)
        if damage == "truncated":
            path.write_bytes(sheet.cache_path(key, cache_dir).read_bytes()[:1000])
        else:
            bad = {"other settings": {**good, "key": key.replace("0.03", "0.031")}, "not a dict": [1, 2],
                   "bad shapes": {**good, "sensitivity": good["sensitivity"][:-1]},
                   "nan": {**good, "reconstruction": good["reconstruction"] * float("nan")},
                   "scaled": {**good, "reconstruction": good["reconstruction"] * 1.5},  # finite, right shapes
                   "copied from other settings": None}[damage]
            if bad is None:  # a valid cache file of other settings, copied over this one's name
                from torchgf.artifacts import save_artifact

                other = sheet.settings_key(2 * math.pi * SKIN_RADIUS, 0.32, 16, MESH, 0.02, 0.5)
                save_artifact(path, {**{n: good[n] for n in sheet.FIELDS}, "key": other}, kind=sheet.KIND,
                              key=sheet.cache_path(other).stem.removeprefix("sheet_"))
            else:
                torch.save(bad, path)
        builds = []
        monkeypatch.setattr(sheet, "build_sheet_model", lambda *a: builds.append(a) or {n: good[n] for n in sheet.FIELDS})
        with pytest.warns(RuntimeWarning, match="unusable"):
            EITSkin(GRID, mesh_size=MESH, cache_dir=tmp_path)
        assert len(builds) == 1
        assert sheet.validate_sheet_model(torch.load(path, weights_only=True), key, 16) is None  # rewritten whole
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            EITSkin(GRID, mesh_size=MESH, cache_dir=tmp_path)
        assert len(builds) == 1

    def test_unwritable_cache_warns_and_still_builds(self, tmp_path, cache_dir, monkeypatch):
        key = sheet.settings_key(2 * math.pi * SKIN_RADIUS, 0.32, 16, MESH, 0.01, 0.5)
        good = torch.load(sheet.cache_path(key, cache_dir), weights_only=True)
        monkeypatch.setattr(sheet, "build_sheet_model", lambda *a: {n: good[n] for n in sheet.FIELDS})
        blocker = tmp_path / "a_file"
        blocker.write_text("not a folder")
        with pytest.warns(RuntimeWarning, match="could not write"):
            built = EITSkin(GRID, mesh_size=MESH, cache_dir=blocker / "cache")
        assert built.num_elements == good["elements"].shape[0]

    def test_without_pyeit_the_error_names_the_extra(self, tmp_path, monkeypatch):
        monkeypatch.setitem(sys.modules, "pyeit", None)
        monkeypatch.setitem(sys.modules, "pyeit.mesh", None)
        with pytest.raises(ImportError, match=r'pip install "torchgf\[eit\]"'):
            sheet.build_sheet_model(0.25, 0.32, 16, MESH, 0.01, 0.5)

        def not_installed(name):
            from importlib.metadata import PackageNotFoundError

            raise PackageNotFoundError(name)

        monkeypatch.setattr("importlib.metadata.version", not_installed)
        with pytest.raises(ImportError, match=r'pip install "torchgf\[eit\]"'):
            EITSkin(GRID, mesh_size=MESH, cache_dir=tmp_path)


class TestChecks:
    @pytest.mark.parametrize("kwargs, match", [
        ({"noise_std": -0.1}, "noise_std"), ({"noise_std": float("nan")}, "noise_std"),
        ({"contact_radius": 0.0}, "contact_radius"), ({"contrast": -1.0}, "contrast"),
        ({"regularisation": 0.0}, "regularisation"), ({"mesh_size": 0.2}, "mesh_size"),
        ({"electrodes": 3}, "electrodes"), ({"prior_exponent": 2.0}, "prior_exponent"),
        ({"false_touch_rate": 0.0}, "false_touch_rate"), ({"touch_threshold": -0.1}, "touch_threshold"),
        ({"rate_hz": 0.0}, "rate_hz"), ({"full_depth": 0.0}, "full_depth"),
        ({"noise_std": 0.05}, "noise_std=0.05 is too high"),  # its threshold would exceed a full press's 1
    ])
    def test_bad_settings_refused_by_name(self, kwargs, match, cache_dir):
        with pytest.raises(ValueError, match=match):
            EITSkin(GRID, **{"mesh_size": MESH, "cache_dir": cache_dir, **kwargs})

    def test_bad_contacts_refused_by_name(self, skin):
        ok = torch.zeros(2, 1)
        with pytest.raises(TypeError, match="s must be a torch.Tensor"):
            skin.sense([0.0], ok, ok)
        with pytest.raises(TypeError, match="phi must be a floating-point"):
            skin.sense(ok, torch.zeros(2, 1, dtype=torch.long), ok)
        with pytest.raises(ValueError, match="pressure must have shape"):
            skin.sense(ok, ok, torch.zeros(2, 1, 1))
        with pytest.raises(ValueError, match="one shape"):
            skin.sense(ok, ok, torch.zeros(2, 2))
        with pytest.raises(ValueError, match="phi holds non-finite"):
            skin.sense(ok, torch.tensor([[0.0], [float("nan")]]), ok)
        with pytest.raises(ValueError, match=r"pressure must be in \[0, 1\]"):
            skin.sense(ok, ok, torch.full((2, 1), 1.5))
        with pytest.raises(ValueError, match="points must have shape"):
            skin(torch.zeros(2, 2), torch.zeros(2))
        with pytest.raises(ValueError, match="points holds non-finite"):
            skin(torch.full((1, 3), float("inf")), torch.zeros(1))
        with pytest.raises(ValueError, match="voltages must have shape"):
            skin.decode(torch.zeros(1, 207))


class TestProperties:
    @settings(max_examples=30, deadline=None)
    @given(st.lists(st.floats(1e-4, 1.0), min_size=1, max_size=20), st.floats(1e-3, 0.2), st.floats(0.1, 100.0))
    def test_threshold_meets_its_bound_tightly_and_scales_with_the_noise(self, stds, rate, scale):
        tau = sheet.threshold_for_rate(torch.tensor(stds, dtype=torch.float64), rate)
        bound = sum(0.5 * math.erfc(tau / (math.sqrt(2) * s)) for s in stds)
        assert bound <= rate * (1 + 1e-9)  # the bound is met
        assert bound == pytest.approx(rate, rel=1e-6)  # and tight: no lower threshold meets it
        assert sheet.threshold_for_rate(torch.tensor(stds, dtype=torch.float64) * scale, rate) == pytest.approx(scale * tau, rel=1e-6)

    @settings(max_examples=25, deadline=None)
    @given(st.floats(-0.16, 0.16), st.floats(-math.pi, math.pi), st.floats(0.05, 1.0))
    def test_any_contact(self, skin, s, phi, pressure):
        """For any press on the sleeve: the tactile vector in [0, 1] with something above 0, the
        voltages reciprocal, the decoded contact a point of the sheet (a convex combination of
        triangle centres), and the same press at the wrapped angle phi + 2 pi reads the same."""
        args = (torch.tensor([[s]], dtype=torch.float64), torch.tensor([[phi]], dtype=torch.float64), torch.tensor([[pressure]], dtype=torch.float64))
        reading = skin.sense(*args, noise=False)
        assert ((reading.tactile >= 0) & (reading.tactile <= 1)).all() and reading.tactile.max() > 0
        u = as_matrix(reading.voltages[0].numpy())
        np.testing.assert_allclose(u, u.T, rtol=1e-6, atol=1e-9)
        x, y = reading.location_mm[0].tolist()
        assert abs(x) <= 500 * skin.width + 1e-6 and abs(y) <= 500 * skin.length + 1e-6
        wrapped = skin.sense(args[0], args[1] + 2 * math.pi, args[2], noise=False)
        torch.testing.assert_close(wrapped.tactile, reading.tactile)
