"""The committed MJCF assets are exactly what telescale.mjcf generates (no hand edits, no drift)."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from telescale.mjcf import build_all

ROOT = Path(__file__).resolve().parents[1] / "assets"


def test_committed_assets_match_the_generator(tmp_path):
    written = build_all(str(tmp_path))
    assert written
    for path in written:
        rel = Path(path).relative_to(tmp_path)
        committed = ROOT / rel
        assert committed.exists(), f"{rel} is generated but not committed"
        if rel.suffix == ".stl":  # compare geometry: STL bytes may vary across trimesh versions
            a, b = trimesh.load_mesh(committed), trimesh.load_mesh(path)
            np.testing.assert_allclose(
                np.sort(a.vertices, axis=0),
                np.sort(b.vertices, axis=0),
                atol=1e-9,
                err_msg=str(rel),
            )
        else:
            assert committed.read_text() == Path(path).read_text(), (
                f"{rel} differs from the generator: run python scripts/build_assets.py"
            )


@pytest.mark.parametrize("folder", ["psm_mjcf", "pegboard"])
def test_every_asset_folder_has_a_readme(folder):
    assert (ROOT / folder / "README.md").exists()


def test_the_endoscope_view_is_its_target_minus_its_position():
    from telescale import board as B

    view = np.subtract(B.ENDOSCOPE_TARGET, B.ENDOSCOPE_POS)
    np.testing.assert_allclose(B.ENDOSCOPE_VIEW, view, rtol=0, atol=1e-15)
