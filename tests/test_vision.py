"""Colour vision (TE): the HSV band against Python's colorsys, winner-take-all at the blob's centre,
target localisation on rendered frames against the projected true centre (<= 1.5 px)."""

from __future__ import annotations

import colorsys
import math

import numpy as np
import pytest
import torch

from torchgf.functional.fields import winner_take_all
from torchgf.vision.color import (
    NAMED_COLOURS,
    ColourBand,
    _smooth,
    colour_band,
    colour_mask,
    image_to_tensor,
    locate_target,
)


def _reference_mask(image: np.ndarray, band: ColourBand) -> tuple[np.ndarray, np.ndarray]:
    """colorsys per pixel: the band membership, and which pixels are within 1e-4 of a threshold."""
    h, w, _ = image.shape
    inside, borderline = np.zeros((h, w), bool), np.zeros((h, w), bool)
    for r in range(h):
        for c in range(w):
            hue, saturation, value = colorsys.rgb_to_hsv(*image[r, c])
            distance = abs((hue * 360.0 - band.hue_deg + 180.0) % 360.0 - 180.0)
            inside[r, c] = distance <= band.hue_tolerance_deg and saturation >= band.min_saturation and value >= band.min_value
            borderline[r, c] = (
                abs(distance - band.hue_tolerance_deg) < 1e-2 or abs(saturation - band.min_saturation) < 1e-4 or abs(value - band.min_value) < 1e-4
            )
    return inside, borderline


class TestColourMask:
    @pytest.mark.parametrize("name", sorted(NAMED_COLOURS))
    def test_against_colorsys(self, name):
        rng = np.random.default_rng(3)
        image = rng.random((24, 32, 3))
        image[:8] = np.asarray(NAMED_COLOURS[name].rgb) * rng.uniform(0.3, 1.0, (8, 32, 1))  # some of the colour itself
        expected, borderline = _reference_mask(image, NAMED_COLOURS[name])
        got = colour_mask(torch.tensor(image, dtype=torch.float32).permute(2, 0, 1)[None], name)[0].numpy().astype(bool)
        assert expected.sum() >= 8
        np.testing.assert_array_equal(got[~borderline], expected[~borderline])

    def test_colour_table_equals_kornia_on_every_pixel(self):
        """8-bit frames go through the colour table; it equals kornia's HSV of each pixel tested
        against the band (the float path), on random colours and on red's neighbourhood."""
        import kornia

        rng = np.random.default_rng(4)
        image = (rng.random((2, 40, 50, 3)) * 255).astype(np.uint8)
        image[1] = np.clip(np.array([200, 40, 40]) + rng.integers(-60, 60, (40, 50, 3)), 0, 255)  # reds, near the band's edges
        as_float = image_to_tensor(image)
        hsv = kornia.color.rgb_to_hsv(as_float)
        band = NAMED_COLOURS["red"]
        hue_distance = torch.remainder(hsv[:, 0] - math.radians(band.hue_deg) + math.pi, 2 * math.pi) - math.pi
        expected = (hue_distance.abs() <= math.radians(band.hue_tolerance_deg)) & (hsv[:, 1] >= band.min_saturation) & (hsv[:, 2] >= band.min_value)
        torch.testing.assert_close(colour_mask(image, "red"), expected.float())  # the table
        torch.testing.assert_close(colour_mask(as_float, "red"), expected.float())  # kornia on candidates
        assert 50 < int(expected.sum()) < 3000
        rgba = np.concatenate([image, np.full((2, 40, 50, 1), 255, np.uint8)], axis=-1)
        torch.testing.assert_close(colour_mask(torch.from_numpy(rgba)[..., :3], "red"), expected.float())  # an RGBA buffer's view

    def test_unknown_colour(self):
        with pytest.raises(ValueError, match=r"unknown colour 'mauve'; known colours: \['blue', 'cyan', 'green', 'magenta', 'red', 'yellow'\]"):
            colour_mask(torch.zeros(1, 3, 4, 4), "mauve")
        with pytest.raises(ValueError, match="unknown colour"):
            locate_target(torch.zeros(1, 3, 4, 4), "mauve")

    def test_custom_band(self):
        band = ColourBand("teal", (0.0, 0.5, 0.5), 180.0, hue_tolerance_deg=10.0)
        assert colour_band(band) is band
        image = torch.zeros(1, 3, 4, 4)
        image[0, 1:, 1, 2] = 0.5
        assert colour_mask(image, band)[0].nonzero().tolist() == [[1, 2]]


class TestImageToTensor:
    def test_layouts(self):
        frame = np.zeros((120, 160, 4), np.uint8)
        frame[10, 20] = (255, 0, 0, 255)
        x = image_to_tensor(frame)
        assert x.shape == (1, 3, 120, 160) and x.dtype == torch.float32 and x.is_contiguous()
        assert x[0, :, 10, 20].tolist() == [1.0, 0.0, 0.0]
        assert image_to_tensor(torch.zeros(2, 5, 6, 3, dtype=torch.uint8)).shape == (2, 3, 5, 6)
        y = torch.rand(2, 3, 5, 6)
        assert image_to_tensor(y) is y

    def test_errors(self):
        with pytest.raises(ValueError, match=r"uint8 image must have shape \(H, W, 3\)"):
            image_to_tensor(np.zeros((5, 6), np.uint8))
        with pytest.raises(ValueError, match=r"float image must have shape \(B, 3, H, W\)"):
            image_to_tensor(torch.zeros(5, 6, 3))
        with pytest.raises(TypeError, match="image must be uint8"):
            image_to_tensor(torch.zeros(1, 3, 4, 4, dtype=torch.long))


def _disc_image(centres, radius=3.7, height=120, width=160) -> torch.Tensor:
    """A grey image with red discs (anti-aliasing-free: pixel centres inside the disc)."""
    image = torch.full((len(centres), 3, height, width), 0.5)
    ys, xs = torch.meshgrid(torch.arange(height, dtype=torch.float64), torch.arange(width, dtype=torch.float64), indexing="ij")
    for b, centre in enumerate(centres):
        if centre is None:
            continue
        inside = (xs - centre[0]) ** 2 + (ys - centre[1]) ** 2 <= radius**2
        image[b, 0][inside], image[b, 1][inside], image[b, 2][inside] = 0.9, 0.05, 0.05
    return image


class TestLocateTarget:
    def test_winner_is_the_blob_centre_not_its_first_pixel(self):
        centres = [(40.3, 30.6), (120.5, 90.2), (2.0, 2.0), (157.4, 117.6)]
        location = locate_target(_disc_image(centres), "red")
        assert location.found.all()
        error = (location.coords.double() - torch.tensor(centres, dtype=torch.float64)).norm(dim=1)
        assert float(error.max()) <= 1.0
        first = locate_target(_disc_image(centres), "red", smoothing_sigma=0).coords
        assert float((first[:2].double() - torch.tensor(centres[:2], dtype=torch.float64)).norm(dim=1).min()) > 2.5

    def test_window_equals_the_whole_field(self):
        """The winner from the smoothed window is a winner of the whole smoothed field (torchgf's
        winner-take-all over kornia's Gaussian blur of the whole binary field)."""
        import kornia

        g = torch.Generator().manual_seed(5)
        image = torch.full((3, 3, 120, 160), 0.4)
        for b in range(3):  # several blobs and specks of red
            for _ in range(4):
                x, y = int(torch.randint(0, 156, (1,), generator=g)), int(torch.randint(0, 116, (1,), generator=g))
                size = int(torch.randint(1, 5, (1,), generator=g))
                image[b, :, y:y + size, x:x + size] = torch.tensor([1.0, 0.0, 0.0])[:, None, None]
        for sigma in (1.0, 2.0, 3.5):
            location = locate_target(image, "red", smoothing_sigma=sigma, subpixel="none")
            k = 2 * int(math.ceil(3 * sigma)) + 1
            whole = kornia.filters.gaussian_blur2d(location.field[:, None], (k, k), (sigma, sigma), border_type="constant")[:, 0]
            expected = winner_take_all(whole)
            x, y = location.coords.long().unbind(dim=1)
            # a maximiser of the whole smoothed field (exact ties of square blobs may break either way)
            torch.testing.assert_close(whole[torch.arange(3), y, x], expected.value, atol=1e-6, rtol=0)
            assert float((location.coords - expected.coords).abs().max()) <= 1.0
            torch.testing.assert_close(_smooth(location.field, sigma), whole, atol=1e-6, rtol=0)

    @pytest.mark.parametrize("radius", [2.0, 3.0, 4.0])
    def test_centroid_is_the_disc_centre_to_a_third_of_a_pixel(self, radius):
        """Discs at random sub-pixel centres (the analytic reference): the centroid of their pixels
        is within 0.3 px of the centre (a digital disc gains or loses whole pixels along its rim;
        measured: at most 0.26-0.28 px at radius 2-3), the whole-pixel winner up to about 0.8 px off."""
        g = torch.Generator().manual_seed(int(radius * 10))
        centres = torch.rand(24, 2, generator=g, dtype=torch.float64) * torch.tensor([140.0, 100.0], dtype=torch.float64) + 10
        image = _disc_image(centres.tolist(), radius=radius)
        error = (locate_target(image, "red").coords.double() - centres).norm(dim=1)
        whole = (locate_target(image, "red", subpixel="none").coords.double() - centres).norm(dim=1)
        assert float(error.max()) <= 0.3
        assert float(whole.max()) > 0.5 and float(error.mean()) < 0.5 * float(whole.mean())

    def test_centroid_is_not_pulled_by_another_blob(self):
        """Only the colour's pixels within the smoothing kernel's reach (3 sigma) of the winner count."""
        image = _disc_image([(60.3, 40.6)], radius=4.0)
        image[0, :, 40:42, 75:77] = torch.tensor([0.9, 0.05, 0.05])[:, None, None]  # a speck 15 px away
        coords = locate_target(image, "red").coords[0].double()
        assert float((coords - torch.tensor([60.3, 40.6], dtype=torch.float64)).norm()) <= 0.3

    def test_not_found(self):
        location = locate_target(_disc_image([None, (50.0, 50.0)]), "red")
        assert location.found.tolist() == [False, True]
        assert torch.isnan(location.coords[0]).all() and location.area[0] == 0
        assert location.field.shape == (2, 120, 160)

    def test_smoothing_argument(self):
        with pytest.raises(ValueError, match="smoothing_sigma must be >= 0 pixels, got -1"):
            locate_target(_disc_image([(5.0, 5.0)]), smoothing_sigma=-1)
        with pytest.raises(ValueError, match="subpixel must be one of"):
            locate_target(_disc_image([(5.0, 5.0)]), subpixel="mean")


def test_locate_target_on_device_gives_the_cpu_numbers(device):
    rgb = torch.rand(2, 3, 24, 32, generator=torch.Generator().manual_seed(1)) * 0.3
    rgb[0, 0, 5:9, 10:14] = 1.0  # a red blob in the first image only
    want = locate_target(rgb, "red")
    got = locate_target(rgb.to(device), "red")
    for g, w in zip(got, want):
        assert g.device.type == device.type
        torch.testing.assert_close(g.cpu(), w, equal_nan=True)


@pytest.fixture(scope="module")
def world():
    from torchgf.sim.jaco.world import JacoSkinWorld

    with JacoSkinWorld(taxel_columns=2, target_radius=0.03) as world:  # the 16-taxel grid these tests walk
        yield world


class TestOnRenderedFrames:
    def test_localisation_error_across_the_field(self, world):
        """The target anywhere in the image (in front of the arm's plane, arm at 3 angles): the
        winner is within 1.5 px of the projected true centre."""
        rng = np.random.default_rng(0)
        errors = []
        for angle in (10.0, 50.0, 95.0):
            world.set_arm_angle(angle)
            for _ in range(20):
                pixel = torch.tensor([rng.uniform(6, 154), rng.uniform(6, 114)], dtype=torch.float64)
                world.place_target(world.pixel_to_plane(pixel, offset=0.12))
                location = locate_target(world.render(), world.config.target_colour)
                assert bool(location.found[0])
                errors.append(float((location.coords[0].double() - world.target_pixel()).norm()))
        world.hide_target()
        assert max(errors) <= 1.5
        assert np.mean(errors) <= 0.8

    def test_target_touching_the_skin(self, world):
        world.set_arm_angle(40.0)
        for taxel in (0, 7, 9, 14):
            touch = world.touch_taxel(taxel)
            location = locate_target(world.observe().rgb, "red")
            assert float((location.coords[0].double() - touch.target_pixel).norm()) <= 1.5
        world.hide_target()

    def test_nothing_red_without_the_target(self, world):
        world.hide_target()
        for angle in (0.0, 100.0):
            world.set_arm_angle(angle)
            assert not bool(locate_target(world.render(), "red").found[0])
        frame = image_to_tensor(world.render())  # float: kornia on the pixels that could be coloured
        for name in NAMED_COLOURS:  # the arm, skin, ground and sky are of no named colour
            assert int(colour_mask(frame, name).sum()) == 0, name

    def test_frames_and_floats_locate_alike(self, world):
        world.set_arm_angle(60.0)
        world.touch_taxel(9)
        frame = world.render()
        by_table, by_kornia = locate_target(frame, "red"), locate_target(image_to_tensor(frame), "red")
        torch.testing.assert_close(by_table.field, by_kornia.field)
        torch.testing.assert_close(by_table.coords, by_kornia.coords)
        world.hide_target()
