"""The installed package finds its bundled files wherever it is installed."""

from __future__ import annotations

import subprocess
import sys


def test_installed_package_finds_its_sample_and_presets(tmp_path):
    # Run outside the source tree, so the installed eqapp (not ./eqapp) is imported.
    code = (
        "import eqapp, eqapp.resources as r\n"
        "from eqapp.core.document.presets import builtin_presets\n"
        "m = eqapp.load_bvh(r.sample_clip())\n"
        "print(m.n_frames, len(builtin_presets()))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    frames, presets = done.stdout.split()
    assert int(frames) == 343 and int(presets) >= 3


def test_python_dash_m_eqapp_help(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "eqapp", "--help"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0
    for command in ("info", "render"):
        assert command in done.stdout
