"""The package as an installed user meets it: no side effects on import, assets inside it."""

import os
import subprocess
import sys
from pathlib import Path


def test_importing_telescale_sets_no_gl_backend_and_loads_no_mujoco():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    code = (
        "import os, sys, telescale, telescale.trial, telescale.study, telescale.env\n"
        "print(os.environ.get('MUJOCO_GL'), 'mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["None", "False"]


def test_the_scene_ships_inside_the_package():
    import telescale
    from telescale.world import DEFAULT_SCENE

    pkg = Path(telescale.__file__).resolve().parent
    assert DEFAULT_SCENE.is_file() and pkg in DEFAULT_SCENE.resolve().parents
    for rel in ("pegboard/pegboard.xml", "psm_mjcf/psm.xml", "psm_mjcf/assets/jaw_1.stl"):
        assert (pkg / "assets" / rel).is_file(), rel
