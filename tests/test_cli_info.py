"""`eqapp info`: the summary, --json, overrides, and one clean line on stderr for bad files."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from eqapp.cli import main

REQUIRED = {
    "joints": int,
    "frames": int,
    "frame_time": float,
    "channels": int,
    "rotation_orders": list,
    "unit": str,
    "up_axis": str,
    "warnings": list,
}


def run_module(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "eqapp", *args], capture_output=True, text=True, timeout=120
    )


def test_info_json_in_process(clip, capsys):
    path = clip("cmu_131_01_mj_start_walk_stop")
    assert main(["info", str(path), "--json"]) == 0
    out, err = capsys.readouterr()
    info = json.loads(out)  # exactly one object
    assert err == ""
    for key, kind in REQUIRED.items():
        assert isinstance(info[key], kind), key
    assert (info["joints"], info["frames"], info["channels"]) == (31, 994, 96)
    assert info["frame_time"] == pytest.approx(0.0083333)
    assert info["rotation_orders"] == ["ZXY", "ZYX"]
    assert all(isinstance(o, str) for o in info["rotation_orders"])
    assert (info["unit"], info["up_axis"]) == ("cmu", "y")
    assert info["warnings"] == []


def test_info_json_subprocess(clip):
    path = clip("perception_neuron_milad_idle")
    result = run_module("info", str(path), "--json")
    assert result.returncode == 0, result.stderr
    info = json.loads(result.stdout)
    assert (info["joints"], info["frames"], info["channels"]) == (59, 422, 354)
    assert info["rotation_orders"] == ["XYZ"]
    assert (info["unit"], info["up_axis"]) == ("cm", "y")
    assert len(info["joints_with_position_channels"]) == 59


def test_info_overrides(clip, capsys):
    path = clip("cmu_02_01_walk")
    assert main(["info", str(path), "--json", "--unit", "inch", "--up", "z"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert (info["unit"], info["up_axis"], info["unit_guessed"]) == ("inch", "z", False)


@pytest.mark.parametrize("up", ["x", "-x", "-y", "-z"])
def test_info_takes_every_up_axis_and_prints_its_sign(clip, capsys, up):
    path = clip("cmu_02_01_walk")
    assert main(["info", str(path), "--json", f"--up={up}"]) == 0
    assert json.loads(capsys.readouterr().out)["up_axis"] == up
    assert main(["info", str(path), f"--up={up}"]) == 0
    assert f"up axis:     {up.upper()}\n" in capsys.readouterr().out


def test_info_text(clip, capsys):
    assert main(["info", str(clip("optitrack_arena_louise_long"))]) == 0
    out = capsys.readouterr().out
    assert "joints:      18 (+5 End Sites)" in out
    assert "frames:      2998 at 100 fps" in out
    assert "rotations:   ZXY" in out
    assert "warnings:    none" in out


def test_info_warnings_in_json(tiny_text, write_bvh, capsys):
    path = write_bvh(tiny_text.rstrip("\n"))
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert "the file does not end with a newline" in info["warnings"]
    assert all(isinstance(w, str) for w in info["warnings"])


BAD = {
    "truncated": lambda t: t.replace("4 5 6 10 20 30 40 50 60\n", ""),
    "non_numeric": lambda t: t.replace("4 5 6", "4 five 6"),
    "absurd_frames": lambda t: t.replace("Frames: 2", "Frames: 1000000000000"),
    "empty": lambda t: "",
}


@pytest.mark.parametrize("kind", list(BAD))
def test_bad_file_in_process(kind, tiny_text, write_bvh, capsys):
    path = write_bvh(BAD[kind](tiny_text))
    assert main(["info", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("eqapp: error: ")
    assert str(path) in err
    assert "Traceback" not in err


@pytest.mark.parametrize("kind", ["truncated", "absurd_frames"])
def test_bad_file_subprocess(kind, tiny_text, write_bvh):
    path = write_bvh(BAD[kind](tiny_text))
    result = run_module("info", str(path), "--json")
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"eqapp: error: {path}:")
    assert "Traceback" not in result.stderr


def test_binary_file_subprocess(write_bvh):
    path = write_bvh(bytes(range(256)) * 64)
    result = run_module("info", str(path))
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    assert "binary file" in result.stderr


def test_missing_file_subprocess(tmp_path):
    result = run_module("info", str(tmp_path / "nowhere.bvh"))
    assert result.returncode == 2
    assert len(result.stderr.splitlines()) == 1
    assert "nowhere.bvh" in result.stderr and "Traceback" not in result.stderr
