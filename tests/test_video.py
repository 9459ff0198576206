"""Vision sensors over the real server (ZeroMQ), and ``python -m reproduction video``.

What is checked: the camera is a vision sensor of every scene; pictures come over the wire with
the size asked for, in CoppeliaSim's layout (RGB, bottom row first: the floor is at the start of
the bytes, the sky at the end); consecutive pictures differ while the robot moves and are equal
when nothing moved (the renderer is deterministic, so a difference is the motion); the error
replies; that a pass never renders (the engine counts its pictures). How fast stepping is with
and without a camera is a ratio measured side by side in ``bench/bench_vision.py``, not here.
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from client.transport import RemoteApiClient, RemoteApiError, SimServerProcess
from sim_server.engines.vision import BACKGROUND

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def biped_server():
    with SimServerProcess(scene="biped", engine="pybullet") as srv:
        yield srv


@pytest.fixture
def official_biped(biped_server):
    """The unmodified PyPI client on the biped server; the camera's resolution put back after."""
    from coppeliasim_zmqremoteapi_client import RemoteAPIClient

    host, port = biped_server.address.rsplit("//", 1)[1].rsplit(":", 1)
    client = RemoteAPIClient(host, int(port))
    sim = client.require("sim")
    sim.stopSimulation()
    cam = sim.getObject("/Camera")
    resolution = sim.getVisionSensorResolution(cam)
    yield sim, cam
    sim.stopSimulation()
    sim.setObjectInt32Param(cam, sim.visionintparam_resolution_x, resolution[0])
    sim.setObjectInt32Param(cam, sim.visionintparam_resolution_y, resolution[1])


def _picture(sim, cam) -> np.ndarray:
    """A picture as an array, rows bottom first as sent."""
    sim.handleVisionSensor(cam)
    data, (w, h) = sim.getVisionSensorImg(cam)
    assert isinstance(data, bytes) and len(data) == w * h * 3
    return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)


def test_camera_frames_over_the_wire(official_biped):
    sim, cam = official_biped
    assert sim.getObjectType(cam) == sim.object_visionsensor_type == 9
    assert sim.getVisionSensorResolution(cam) == [240, 320]  # the biped's portrait camera
    assert sim.setObjectInt32Param(cam, sim.visionintparam_resolution_x, 120) == 1
    assert sim.setObjectInt32Param(cam, sim.visionintparam_resolution_y, 160) == 1
    assert sim.getObjectInt32Param(cam, sim.visionintparam_resolution_y) == 160
    assert sim.getVisionSensorResolution(cam) == [120, 160]

    assert sim.handleVisionSensor(cam) == (0, [], [])
    data, res = sim.getVisionSensorImg(cam)
    assert res == [120, 160] and len(data) == 120 * 160 * 3
    first = np.frombuffer(data, dtype=np.uint8).reshape(160, 120, 3)
    # CoppeliaSim's row order: the first row is the bottom of the picture (the floor), the last
    # the top (mostly the sky colour the renderer gives empty pixels).
    sky = np.all(first == np.array([int(255 * c) for c in BACKGROUND], dtype=np.uint8), axis=2)
    assert sky[-1].mean() > 0.8 and sky[0].mean() == 0.0
    # Greyscale (options bit 0) and a region (pos, size): CoppeliaSim 4.6's signature.
    grey, grey_res = sim.getVisionSensorImg(cam, 1, 0.0, [8, 4], [16, 10])
    assert grey_res == [16, 10] and len(grey) == 160

    # Still: the same picture twice. Moving (the ball released, then the robot struck): every
    # picture differs from the one before.
    assert np.array_equal(_picture(sim, cam), first)
    sim.setStepping(True)
    sim.startSimulation()
    assert sim.setObjectInt32Param(cam, sim.visionintparam_resolution_x, 32) == 0  # not while running
    pictures = []
    for _ in range(5):
        for _ in range(20):
            sim.step()
        pictures.append(_picture(sim, cam))
    assert sim.getInt32Signal("ballHit") == 1  # the last pictures show the struck robot
    for before, after in zip([first] + pictures, pictures):
        changed = int(np.any(before != after, axis=2).sum())
        # measured 32, 101, 182 (the ball swinging in), 874, 906 (the robot struck) of 19200
        assert changed >= 10, changed
    sim.setStepping(False)


def test_vision_errors(official_biped, pybullet_server, reference_server):
    sim, cam = official_biped
    for bad in (0, -3, 1025):
        with pytest.raises(Exception, match="invalid resolution"):
            sim.setObjectInt32Param(cam, sim.visionintparam_resolution_x, bad)
    waist = sim.getObject("/waist")
    for call in (sim.handleVisionSensor, sim.getVisionSensorImg, sim.getVisionSensorResolution):
        with pytest.raises(Exception, match="object is not a vision sensor"):
            call(waist)
    with pytest.raises(Exception, match="object does not exist"):
        sim.handleVisionSensor(9999)
    sim.handleVisionSensor(cam)
    with pytest.raises(Exception, match="region lies outside the image"):
        sim.getVisionSensorImg(cam, 0, 0.0, [200, 0], [100, 10])
    # A resolution change drops the last picture: there is none of the new size yet.
    sim.setObjectInt32Param(cam, sim.visionintparam_resolution_x, 100)
    with pytest.raises(Exception, match="has no image yet"):
        sim.getVisionSensorImg(cam)

    # A fresh server has taken no picture; the reference engine cannot draw.
    with RemoteApiClient(pybullet_server.address) as c:
        fresh = c.require("sim")
        cart_cam = fresh.getObject("/Camera")
        with pytest.raises(RemoteApiError, match=r"in sim.getVisionSensorImg: the vision sensor "
                                                 r"has no image yet"):
            fresh.getVisionSensorImg(cart_cam)
        fresh.handleVisionSensor(fresh.handle_all)
        assert fresh.getVisionSensorImg(cart_cam)[1] == [320, 240]
    with RemoteApiClient(reference_server.address) as c:
        ref = c.require("sim")
        with pytest.raises(RemoteApiError, match="the reference engine cannot render images"):
            ref.handleVisionSensor(ref.getObject("/Camera"))


def test_passes_never_render():
    """Only sim.handleVisionSensor draws: stepping, with the scene's camera in place, never does
    (so stepping costs what it did before cameras existed; bench/bench_vision.py measures it)."""
    from sim_server.local import LocalClient

    with LocalClient("biped", "pybullet") as local:
        sim = local.require("sim")
        sensor = local.simulation.engine.vision_sensors[sim.getObject("/Camera")]
        sim.setStepping(True)
        sim.startSimulation()
        for _ in range(50):
            sim.callScriptFunction("envStep@Robot", sim.scripttype_childscript, 1.0)
        assert sensor.renders == 0 and sensor.image is None
        sim.handleVisionSensor(sensor.handle)
        assert sensor.renders == 1


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None,
                    reason="the 'video' extra (imageio, imageio-ffmpeg) is not installed: "
                           "pip install -e '.[video]'")
def test_video_tool_writes_mp4_and_gif(biped_server, tmp_path):
    """``python -m reproduction video --sim ADDRESS``: a short comparison filmed on a running
    server, read back."""
    import imageio.v2 as imageio

    cmd = [sys.executable, "-m", "reproduction", "video", "--no-runs", "--steps", "12", "--every",
           "4", "--resolution", "48x64", "--out", str(tmp_path), "--sim", biped_server.address]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    mp4, gif = tmp_path / "video-biped.mp4", tmp_path / "video-biped.gif"
    assert mp4.stat().st_size > 0 and gif.stat().st_size > 0
    frames = imageio.mimread(mp4)
    # the swing (≈ 0.7 s, a picture every 4 steps) and the 12 steps after the hit, two panels
    assert len(frames) > 15
    assert frames[0].shape[1] == 2 * 48 and frames[0].shape[2] == 3
    assert "waist locked" in proc.stderr and "model-ZMP" in proc.stderr
    # what the docs say of a video comes from its record: the command, the impact, each panel
    from reproduction.studies import video

    record = json.loads((tmp_path / "video-biped.json").read_text())
    assert record["command"].endswith("--no-runs --steps 12 --every 4 --resolution 48x64")
    assert [p["label"] for p in record["panels"]] == ["waist locked", "model-ZMP (classical)"]
    assert all(p["steps"] == 12 and p["fell_at_s"] is None for p in record["panels"])
    said = "\n".join(video.docs_lines(tmp_path))
    assert f"{record['impact']['impact_momentum']:.1f} N·s" in said and "| waist locked | controller |" in said
