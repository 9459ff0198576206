"""``python -m reproduction video`` (``make video``): episodes of several policies on the same
disturbance, filmed through the remote API's vision sensor and shown side by side, as the paper's
supplementary video shows its biped.

Biped (``--task biped``, the default): the ball of the scene's own impact (3.25 kg released 30°
above horizontal, Fig. 3a: ≈ 17.6 N·s; ``--ball-mass``, ``--release-angle`` choose another)
strikes the robot, then each panel's policy acts for up to 3 s: the waist locked, the model-ZMP
controller (the classical one, ``client.controllers``), and trained agents from run directories
(``--run DIR``, DDPG or model-based MPC, each rebuilt from its ``run.json`` and last checkpoint by
``client.run_dir.load_agent``). With no ``--run``, one run per algorithm that ``make figure-13``
left is taken (the lowest seed; paper-scale runs before smoke ones); with none, locked vs
classical only, and the tool says so. The swing before the hit is filmed once (the waist is held
still then, whatever the policy, and the physics is deterministic) and shown in every panel.
Beneath each panel: the ZMP's trace (the env's observation, Eqs. (1)–(4)) in a top view of the
support polygon, forward to the right as in the picture; in the header the simulation time and
the ball's momentum at the hit.

Cart-table (``--task cart-table-1`` or ``-2``): no force, the LQR of Eq. (6) and trained agents
(``--run DIR``, default: one per algorithm that ``make figure-9`` left), the same way, with the
table's tilt against time and the ±15° limit beneath each panel.

Every picture is taken by the server (``sim.handleVisionSensor`` then ``sim.getVisionSensorImg``
on ``/Camera``, docs/protocol.md, Vision sensors) through the env's own connection, so
``--sim ADDRESS`` films a remote server's episodes. A picture is taken every ``--every`` steps
(2: 50 frames per simulated second; the MP4 plays in real time).

Output: ``<out>/video-<task>.mp4`` (H.264 by the ffmpeg that the ``imageio-ffmpeg`` package ships:
``pip install -e '.[video]'``) and a small ``<out>/video-<task>.gif`` (half size, every other
frame; Pillow only) for the README.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from client.algorithms import ALGORITHM_LABELS
from client.controllers import CartTableLQR, LockedWaist, ModelZmpController
from client.rollout import Policy, agent_policy, run_episode
from client.run_dir import (CHECKPOINT, POLICY_FILE, DamagedRun, agent_manifest, load_agent,
                            run_status)
from client.tasks import TASKS
from client.transport import Remote

from ..core import provenance
from ..core.runs import LEDGER
from ..report.tables import markdown_table

REPO = Path(__file__).resolve().parents[2]
RESULTS = REPO / "results"
CAMERA = "/Camera"

# Colours (RGB) of the drawing around the pictures.
INK, PAPER, GRID = (25, 25, 30), (250, 250, 247), (200, 200, 200)
TRACE, NOW, POLYGON, FELL = (30, 90, 200), (220, 40, 30), (120, 120, 120), (200, 30, 30)


# ----------------------------------------------------------------------------- the camera

class Camera:
    """The scene's vision sensor, over whatever connection ``sim`` is (remote or in-process)."""

    def __init__(self, sim: Any, path: str = CAMERA, resolution: tuple[int, int] | None = None):
        self.sim = sim
        self.handle = sim.getObject(path)
        if resolution is not None:
            # Settable only while stopped (docs/protocol.md, Vision sensors).
            sim.stopSimulation()
            for param, value in zip((sim.visionintparam_resolution_x,
                                     sim.visionintparam_resolution_y), resolution):
                sim.setObjectInt32Param(self.handle, param, int(value))
        self.resolution = tuple(sim.getVisionSensorResolution(self.handle))
        self.pictures = 0
        self.seconds = 0.0  # wall time spent taking and fetching pictures

    def grab(self) -> np.ndarray:
        """A picture now, top row first (the server sends CoppeliaSim's bottom-up rows)."""
        t0 = time.perf_counter()
        self.sim.handleVisionSensor(self.handle)
        data, (w, h) = self.sim.getVisionSensorImg(self.handle)
        image = np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)[::-1]
        self.pictures += 1
        self.seconds += time.perf_counter() - t0
        return image


# ----------------------------------------------------------------------------- recordings

@dataclass
class Recording:
    """One panel: its pictures (with their simulation times) and its trace at every step."""

    label: str
    source: str = ""
    frames: list[np.ndarray] = field(default_factory=list)
    frame_times: list[float] = field(default_factory=list)
    trace: list[tuple[float, float, float]] = field(default_factory=list)  # (t, a, b) per step
    fell_at: float | None = None
    end_time: float = 0.0
    steps: int = 0
    reset_info: dict = field(default_factory=dict)  # what the env's reset said (the impact)


@dataclass
class Contender:
    label: str
    policy: Policy
    source: str = ""   # the run directory or policy export it was loaded from; "" for a controller


def record(env: Any, camera: Camera, contender: Contender, every: int,
           trace_of: Callable[[np.ndarray, dict], tuple[float, float]],
           options: dict | None = None, seed: int = 0) -> Recording:
    """One episode of ``contender`` through ``client.rollout.run_episode``: a picture of every
    ``every``-th state the policy acts on and of the last one, the trace at every step. One
    ``seed`` for every panel, so a task that draws its start (cart-table task 2) starts alike."""
    rec = Recording(contender.label, source=contender.source)
    calls = [0]

    def filming_policy(obs: np.ndarray, info: dict) -> Any:
        if calls[0] == 0:
            rec.trace.append((float(info["sim_time"]), *trace_of(obs, info)))
        if calls[0] % every == 0:
            rec.frames.append(camera.grab())
            rec.frame_times.append(float(info["sim_time"]))
        calls[0] += 1
        return contender.policy(obs, info)

    def on_step(obs, action, reward, next_obs, terminated, truncated, info) -> None:
        rec.trace.append((float(info["sim_time"]), *trace_of(next_obs, info)))
        if terminated or truncated:
            rec.frames.append(camera.grab())
            rec.frame_times.append(float(info["sim_time"]))

    episode = run_episode(env, filming_policy, seed=seed, options=options, on_step=on_step)
    rec.reset_info = dict(episode.reset_info)
    rec.steps = episode.steps
    rec.end_time = episode.sim_time
    rec.fell_at = episode.sim_time if episode.terminated else None
    return rec


def biped_preroll(env: Any, camera: Camera, mass: float, angle_deg: float,
                  every: int) -> tuple[list[np.ndarray], list[float]]:
    """The ball's swing up to the hit, filmed once: the waist is held still until the hit
    whatever the policy, so every episode's swing is this one (the physics is deterministic)."""
    sim, script = env.sim, env.sim.scripttype_childscript
    sim.stopSimulation()
    while sim.getSimulationState() != sim.simulation_stopped:
        pass
    sim.callScriptFunction("setParameter@Robot", script, "ball_mass", float(mass))
    sim.callScriptFunction("setParameter@Robot", script, "release_angle_deg", float(angle_deg))
    frames, times = [camera.grab()], [0.0]
    sim.setStepping(True)
    sim.startSimulation()
    try:
        for k in range(1, int(round(env.hit_timeout_s / env.dt)) + 1):
            raw = sim.callScriptFunction("envStep@Robot", script, 0.0)
            if raw["hit"]:
                break
            if k % every == 0:
                frames.append(camera.grab())
                times.append(float(raw["t"]))
    finally:
        sim.stopSimulation()
    return frames, times


# ----------------------------------------------------------------------------- drawing

def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one bitmap size only
        return ImageFont.load_default()


@dataclass
class Layout:
    panel_w: int
    image_h: int
    header_h: int = 46
    label_h: int = 34
    plot_h: int = 120

    @property
    def panel_h(self) -> int:
        return self.label_h + self.image_h + self.plot_h


class Composer:
    """Draws one composed frame: header, then per panel a label, the picture and its plot."""

    def __init__(self, n_panels: int, layout: Layout, header: Callable[[float], tuple[str, str]],
                 plot: Callable[[Any, tuple[int, int, int, int], Recording, float], None]):
        self.n, self.layout, self.header, self.plot = n_panels, layout, header, plot
        width = n_panels * layout.panel_w
        height = layout.header_h + layout.panel_h
        # H.264 in yuv420p needs even sides
        self.size = (width + width % 2, height + height % 2)
        self.font_big, self.font, self.font_small = _font(17), _font(14), _font(11)

    def frame(self, t: float, pictures: Sequence[np.ndarray], recs: Sequence[Recording],
              ended: Sequence[bool]) -> np.ndarray:
        from PIL import Image, ImageDraw

        lay = self.layout
        canvas = Image.new("RGB", self.size, PAPER)
        draw = ImageDraw.Draw(canvas)
        title, clock = self.header(t)
        draw.text((8, 5), title, fill=INK, font=self.font_big)
        draw.text((8, 27), clock, fill=INK, font=self.font)
        for k, (picture, rec) in enumerate(zip(pictures, recs)):
            x0 = k * lay.panel_w
            y0 = lay.header_h
            draw.line([(x0, y0), (x0, y0 + lay.panel_h)], fill=GRID)
            draw.text((x0 + 6, y0 + 2), rec.label, fill=INK, font=self.font)
            if rec.fell_at is not None and t >= rec.fell_at - 1e-9:
                status, colour = f"fell at {rec.fell_at:.2f} s", FELL
            elif ended[k]:
                status, colour = f"still up at {rec.end_time:.2f} s", (20, 120, 40)
            else:
                status, colour = "", INK
            draw.text((x0 + 6, y0 + 18), status, fill=colour, font=self.font_small)
            canvas.paste(Image.fromarray(np.ascontiguousarray(picture)), (x0, y0 + lay.label_h))
            box = (x0 + 4, y0 + lay.label_h + lay.image_h + 4, x0 + lay.panel_w - 4,
                   y0 + lay.panel_h - 4)
            self.plot(draw, box, rec, t)
        return np.asarray(canvas)


def zmp_plot(feet: list[tuple[float, float]], foot_length: float, foot_width: float,
             font: Any) -> Callable[[Any, tuple[int, int, int, int], Recording, float], None]:
    """Top view of the support polygon (both soles, relative to its centre; +x forward to the
    right, +y left up) with the ZMP's path so far and where it is now."""
    half_l, half_w = 0.5 * foot_length, 0.5 * foot_width
    xs = [fx + s * half_l for fx, _ in feet for s in (-1, 1)]
    ys = [fy + s * half_w for _, fy in feet for s in (-1, 1)]
    span_x = max(abs(v) for v in xs) * 1.35
    span_y = max(abs(v) for v in ys) * 1.2

    def draw_it(draw: Any, box: tuple[int, int, int, int], rec: Recording, t: float) -> None:
        x0, y0, x1, y1 = box
        y1 -= 12  # room for the caption
        scale = min((x1 - x0) / (2 * span_x), (y1 - y0) / (2 * span_y))
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)

        def px(x: float, y: float) -> tuple[float, float]:
            return cx + scale * x, cy - scale * y

        draw.rectangle([px(min(xs), max(ys)), px(max(xs), min(ys))], outline=POLYGON)
        for fx, fy in feet:
            draw.rectangle([px(fx - half_l, fy + half_w), px(fx + half_l, fy - half_w)],
                           fill=(232, 225, 210), outline=(150, 140, 120))
        draw.line([px(-span_x, 0), px(span_x, 0)], fill=GRID)
        draw.line([px(0, -span_y), px(0, span_y)], fill=GRID)
        points = [px(max(-span_x, min(span_x, a)), max(-span_y, min(span_y, b)))
                  for tt, a, b in rec.trace if tt <= t + 1e-9]
        if len(points) > 1:
            draw.line(points, fill=TRACE, width=2)
        if points:
            u, v = points[-1]
            draw.ellipse([u - 3, v - 3, u + 3, v + 3], fill=NOW)
        draw.text((x0, y1 + 1), "ZMP in the support polygon, top view",
                  fill=(90, 90, 90), font=font)
    return draw_it


def tilt_plot(duration: float, limit_deg: float,
              font: Any) -> Callable[[Any, tuple[int, int, int, int], Recording, float], None]:
    """The table's tilt θ (°) against time, with the ±limit that ends an episode. (Pillow's
    default font has no Greek letters: the captions spell them out.)"""
    span = 1.2 * limit_deg

    def draw_it(draw: Any, box: tuple[int, int, int, int], rec: Recording, t: float) -> None:
        x0, y0, x1, y1 = box
        y1 -= 12

        def px(tt: float, deg: float) -> tuple[float, float]:
            return (x0 + (x1 - x0) * tt / duration,
                    0.5 * (y0 + y1) - 0.5 * (y1 - y0) * max(-span, min(span, deg)) / span)

        for level in (-limit_deg, limit_deg):
            draw.line([px(0, level), px(duration, level)], fill=FELL)
        draw.line([px(0, 0), px(duration, 0)], fill=GRID)
        points = [px(tt, a) for tt, a, _ in rec.trace if tt <= t + 1e-9]
        if len(points) > 1:
            draw.line(points, fill=TRACE, width=2)
        draw.text((x0, y1 + 1), f"tilt (°) over {duration:.0f} s; red: ±{limit_deg:.0f}°",
                  fill=(90, 90, 90), font=font)
    return draw_it


def compose(recordings: list[Recording], composer: Composer,
            preroll: tuple[list[np.ndarray], list[float]] | None = None) -> Iterator[np.ndarray]:
    """Every composed frame, one at a time: the shared swing (if any), then the episodes side
    by side, each panel holding its last picture once its episode is over."""
    if preroll is not None:
        for picture, t in zip(*preroll):
            yield composer.frame(t, [picture] * len(recordings), recordings,
                                 [False] * len(recordings))
    longest = max(recordings, key=lambda r: len(r.frames))
    for k, t in enumerate(longest.frame_times):
        pictures = [r.frames[min(k, len(r.frames) - 1)] for r in recordings]
        ended = [k >= len(r.frames) - 1 for r in recordings]
        yield composer.frame(t, pictures, recordings, ended)


# ----------------------------------------------------------------------------- writing

class Mp4Writer:
    """H.264 through imageio-ffmpeg (its own ffmpeg binary), one frame at a time."""

    def __init__(self, path: Path, fps: float) -> None:
        try:
            import imageio.v2 as imageio
        except ImportError:
            raise SystemExit(MISSING_EXTRA) from None
        # macro_block_size=1: the frame is even-sized already; imageio would otherwise rescale it
        self._writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=7,
                                          macro_block_size=1, ffmpeg_log_level="error",
                                          pixelformat="yuv420p")

    def append(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)

    def close(self) -> None:
        self._writer.close()


class GifWriter:
    """A small GIF: every ``step``-th frame at ``scale``, one shared palette (Pillow only).
    Frames are kept downscaled, so a long video does not hold full-size frames in memory."""

    def __init__(self, path: Path, fps: float, scale: float = 0.5, step: int = 2) -> None:
        self.path, self.fps, self.scale, self.step = path, fps, scale, step
        self._images: list[Any] = []
        self._count = 0

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image

        if self._count % self.step == 0:
            size = (int(frame.shape[1] * self.scale), int(frame.shape[0] * self.scale))
            self._images.append(Image.fromarray(frame).resize(size, Image.LANCZOS))
        self._count += 1

    def close(self) -> None:
        from PIL import Image

        images = self._images + [self._images[-1]] * 25  # hold the end a moment before the loop
        # One palette for all, from the first, middle and last frames side by side (a palette
        # of one frame alone lacks colours the others need and paints them wrong).
        w, h = images[0].size
        sample = Image.new("RGB", (3 * w, h))
        for k, im in enumerate((images[0], images[len(self._images) // 2], self._images[-1])):
            sample.paste(im, (k * w, 0))
        palette = sample.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
        frames[0].save(self.path, save_all=True, append_images=frames[1:], loop=0,
                       duration=int(round(1000.0 * self.step / self.fps)), optimize=True)


# ----------------------------------------------------------------------------- runs and policies

def default_runs(task: str, algos: Sequence[str], trees: Sequence[Path] | None = None) -> list[Path]:
    """One finished run or policy export per algorithm (its lowest seed) of ``task``, from the
    first of ``trees`` (folders of ``<task>/<algo>/seed<N>``) that holds one: by default
    paper-scale runs under results/runs/, else smoke ones under results/smoke/runs/."""
    trees = [RESULTS / "runs", RESULTS / "smoke" / "runs"] if trees is None else trees
    chosen = []
    for algo in algos:
        for tree in trees:
            candidates = sorted((Path(tree) / task / algo).glob("seed*"),
                                key=lambda d: (len(d.name), d.name))
            found = [d for d in candidates if (d / POLICY_FILE).exists()
                     or (run_status(d) == "complete" and (d / CHECKPOINT).exists())]
            if found:
                chosen.append(found[0])
                break
    return chosen


SHORT_LABELS = {"mbmpc": "MB-MPC", "ac_mc": "MC-AC", "ac_td": "TD-AC",   # a panel is narrow
                "sac": "SAC (ext.)"}


def run_label(run: Path) -> str:
    try:
        manifest = agent_manifest(run) or {}
    except DamagedRun:
        manifest = {}
    algo = manifest.get("algorithm", "?")
    name = SHORT_LABELS.get(algo, ALGORITHM_LABELS.get(algo, algo))
    smoke = " (smoke)" if "smoke" in run.parts else ""
    return f"{name}, seed {manifest.get('seed', '?')}{smoke}"


def trained(runs: Sequence[Path], env: Any) -> list[Contender]:
    out = []
    for run in runs:
        try:
            agent = load_agent(Path(run), env)
        except Exception as exc:  # not a run, another task's, missing checkpoint: say so, go on
            print(f"video: skipping run {run}: {exc}", file=sys.stderr)
            continue
        out.append(Contender(run_label(Path(run)), agent_policy(agent, explore=False), str(run)))
    return out


# ----------------------------------------------------------------------------- the two tasks

def film_biped(env: Any, camera: Camera, runs: Sequence[Path], mass: float, angle: float,
               every: int) -> tuple[Iterator[np.ndarray], list[Recording]]:
    w_max = float(env.action_space.high[0])
    contenders = [Contender("waist locked", LockedWaist()),
                  Contender("model-ZMP (classical)", ModelZmpController(max_velocity=w_max))]
    contenders += trained(runs, env)
    sim = env.sim
    # Foot centres (the sensors sit above them) relative to their midpoint, the env's ZMP origin.
    soles = [sim.getObjectPosition(sim.getObject(f"/{side}FootSensor"))[:2]
             for side in ("left", "right")]
    centre = [0.5 * (soles[0][i] + soles[1][i]) for i in range(2)]
    feet = [(s[0] - centre[0], s[1] - centre[1]) for s in soles]
    preroll = biped_preroll(env, camera, mass, angle, every)
    options = {"ball_mass": mass, "release_angle_deg": angle}
    recordings = []
    for c in contenders:
        t0 = time.perf_counter()
        recordings.append(record(env, camera, c, every, lambda obs, info: (float(obs[0]), float(obs[1])),
                                 options))
        r = recordings[-1]
        print(f"video: {c.label}: {r.steps} steps, "
              f"{'fell at %.2f s' % r.fell_at if r.fell_at is not None else 'standing'}, "
              f"{len(r.frames)} pictures ({time.perf_counter() - t0:.1f} s)", file=sys.stderr)
    hit = recordings[0].reset_info  # the same impact in every episode
    momentum, hit_time = hit.get("impact_momentum"), hit.get("hit_time")

    def header(t: float) -> tuple[str, str]:
        ball = f"ball {mass:g} kg released {angle:g}° above horizontal"
        if momentum is None:
            return f"{ball}: no hit", f"t = {t:5.2f} s"
        when = ("before the hit" if t < hit_time - 1e-9
                else f"{t - hit_time:4.2f} s after the hit")
        return (f"{ball}: impact momentum {momentum:.1f} N·s",
                f"t = {t:5.2f} s (simulation time), {when}")

    layout = Layout(camera.resolution[0], camera.resolution[1])
    composer = Composer(len(recordings), layout, header, None)  # plot set below (needs a font)
    d = env.params
    composer.plot = zmp_plot(feet, float(d["foot_length"]), float(d["foot_width"]),
                             composer.font_small)
    return compose(recordings, composer, preroll), recordings


def film_cart_table(env: Any, camera: Camera, runs: Sequence[Path], every: int,
                    theta0_deg: float | None) -> tuple[Iterator[np.ndarray], list[Recording]]:
    contenders = [Contender("no force", lambda obs, info: np.zeros(1, dtype=np.float32)),
                  Contender("LQR (Eq. 6)", CartTableLQR(env.params, dt=env.dt))]
    contenders += trained(runs, env)
    options = None if theta0_deg is None else {"theta0": math.radians(theta0_deg)}
    recordings = []
    theta0 = None
    for c in contenders:
        rec = record(env, camera, c, every,
                     lambda obs, info: (math.degrees(math.atan2(float(obs[1]), float(obs[0]))), 0.0),
                     options)
        recordings.append(rec)
        theta0 = rec.trace[0][1]
        print(f"video: {c.label}: {rec.steps} steps, "
              f"{'fell at %.2f s' % rec.fell_at if rec.fell_at is not None else 'balanced'}",
              file=sys.stderr)
    duration = env.max_episode_steps * env.dt

    def header(t: float) -> tuple[str, str]:
        return (f"cart-table task {env.task}: table released at {theta0:.2f}° tilt, cart at rest",
                f"t = {t:5.2f} s (simulation time)")

    layout = Layout(camera.resolution[0], camera.resolution[1], plot_h=90)
    composer = Composer(len(recordings), layout, header, None)
    composer.plot = tilt_plot(duration, 15.0, composer.font_small)
    return compose(recordings, composer), recordings


# ----------------------------------------------------------------------------- CLI

def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m reproduction video", description=__doc__.split("\n\n")[0])
    p.add_argument("--task", default="biped", choices=sorted(TASKS))
    p.add_argument("--run", action="append", default=None, metavar="DIR",
                   help="a trained run directory (repeat for several); default: one per "
                        "algorithm that make figure-13 (biped) or figure-9 (cart-table) left")
    p.add_argument("--no-runs", action="store_true", help="the classical policies only")
    p.add_argument("--from", dest="source", choices=("results", "ledger"), default="results",
                   help="where the default agents come from: the runs under results/ (default), "
                        "or the policy exports of the evidence ledger (FROM; ledger/agents/)")
    p.add_argument("--ledger", type=Path, default=LEDGER, metavar="DIR",
                   help="the ledger --from ledger reads (default: the repo's ledger/)")
    p.add_argument("--ball-mass", type=float, default=None, help="kg (biped; default the scene's)")
    p.add_argument("--release-angle", type=float, default=None,
                   help="° above horizontal (biped; default the scene's)")
    p.add_argument("--theta0", type=float, default=None, help="° (cart-table; default the task's)")
    p.add_argument("--steps", type=int, default=None,
                   help="episode length limit (default: 300 for the biped, 500 for the cart-table)")
    p.add_argument("--every", type=int, default=None,
                   help="a picture every N steps (default 2 for the biped, 4 for the cart-table)")
    p.add_argument("--resolution", default=None, metavar="WxH",
                   help="the camera's resolution (default: the scene's, 240x320 / 320x240)")
    p.add_argument("--out", default=str(RESULTS), help="output directory (default results/)")
    p.add_argument("--gif", default=None, help="where the GIF goes (default <out>/video-<task>.gif)")
    p.add_argument("--no-mp4", action="store_true", help="the GIF only (no imageio needed)")
    p.add_argument("--sim", default=None, metavar="ADDRESS",
                   help="a running sim server (tcp://host:port); default: an embedded one")
    p.add_argument("--sim-keys", default=None, metavar="DIR", help="CURVE keys for --sim")
    return p.parse_args(argv)


MISSING_EXTRA = ("video: writing MP4 needs the 'video' extra: pip install -e '.[video]' "
                 "(imageio and imageio-ffmpeg, which ships its own ffmpeg); or --no-mp4 for the "
                 "GIF alone")


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    t_start = time.perf_counter()
    if not args.no_mp4 and (importlib.util.find_spec("imageio") is None
                            or importlib.util.find_spec("imageio_ffmpeg") is None):
        raise SystemExit(MISSING_EXTRA)  # before filming, not after
    task = TASKS[args.task]
    biped = task.scene == "biped"
    every = args.every or (2 if biped else 4)
    steps = args.steps or (300 if biped else 500)
    resolution = None
    if args.resolution:
        w, _, h = args.resolution.lower().partition("x")
        resolution = (int(w), int(h))
    if args.run is not None:
        runs = [Path(r) for r in args.run]
    elif args.no_runs:
        runs = []
    else:
        # the paper's algorithms, and SAC (an extension, labelled so) where its runs exist
        trees = [Path(args.ledger) / "agents"] if args.source == "ledger" else None
        runs = default_runs(task.name, ("ddpg", "mbmpc", "sac") if biped else ("ddpg", "ppo", "mbmpc"),
                            trees)
        if not runs:
            made_by = "make figure-13" if biped else "make figure-9"
            where = (f"{trees[0]}" if trees else "results/runs or results/smoke/runs "
                     f"(run {made_by} first)")
            print(f"video: no trained {task.name} runs under {where}: the classical policies only",
                  file=sys.stderr)
    measurement = provenance.Measurement(_command(args, runs))
    sim = None if args.sim is None else Remote(args.sim, args.sim_keys)
    env = task.make_env(sim=sim, max_episode_steps=steps)
    try:
        camera = Camera(env.sim, resolution=resolution)
        if biped:
            mass = env.ball_mass if args.ball_mass is None else args.ball_mass
            angle = env.release_angle_deg if args.release_angle is None else args.release_angle
            frames, recordings = film_biped(env, camera, runs, mass, angle, every)
        else:
            frames, recordings = film_cart_table(env, camera, runs, every, args.theta0)
    finally:
        env.close()  # every picture is taken by now: composing needs no server
    fps = 1.0 / (env.dt * every)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "video-" + task.name
    gif = Path(args.gif) if args.gif else out / f"{stem}.gif"
    gif.parent.mkdir(parents=True, exist_ok=True)
    mp4 = None if args.no_mp4 else out / f"{stem}.mp4"
    writers: list[Any] = [GifWriter(gif, fps)] + ([] if mp4 is None else [Mp4Writer(mp4, fps)])
    count, shape = 0, (0, 0)
    for frame in frames:
        for writer in writers:
            writer.append(frame)
        count, shape = count + 1, frame.shape
    for writer in writers:
        writer.close()
    written = [p for p in (mp4, gif) if p is not None]
    per_picture = 1e3 * camera.seconds / max(1, camera.pictures)
    print(f"video: {count} frames of {shape[1]}x{shape[0]} at {fps:g} fps; {camera.pictures} "
          f"pictures, {per_picture:.0f} ms each over the wire; "
          f"{time.perf_counter() - t_start:.0f} s in all", file=sys.stderr)
    record = out / f"{stem}.json"
    write_record(record, measurement, task.name, recordings)
    for path in [*written, record]:
        print(f"video: wrote {path} ({os.path.getsize(path) / 1e6:.2f} MB)")
    return 0


def _command(args: argparse.Namespace, runs: Sequence[Path]) -> str:
    """The command that films these panels again (the video's record)."""
    chosen = " ".join(f"--run {r}" for r in runs) if args.run is not None else (
        "--no-runs" if args.no_runs else f"--from {args.source}")
    given = [f"--{name.replace('_', '-')} {getattr(args, name)}"
             for name in ("ball_mass", "release_angle", "theta0", "steps", "every", "resolution")
             if getattr(args, name) is not None]
    return " ".join(["python -m reproduction video --task", args.task, chosen, *given])


def _shown(source: str) -> str:
    """A panel's source as the docs show it: inside the repo, relative to it."""
    path = Path(source)
    return str(path.relative_to(REPO)) if source and path.is_relative_to(REPO) else source


def write_record(path: Path, measurement: provenance.Measurement, task: str,
                 recordings: Sequence[Recording]) -> None:
    """``video-<task>.json``: who filmed it, where and how (the provenance record), the impact,
    and each panel's policy, where it was loaded from and how its episode ended: what the
    docs say of the video, kept beside it (the GIF's bytes vary with the font libraries)."""
    hit = recordings[0].reset_info if recordings else {}
    panels = [{"label": r.label, "source": _shown(r.source), "steps": r.steps,
               "fell_at_s": None if r.fell_at is None else round(r.fell_at, 4),
               "end_time_s": round(r.end_time, 4)} for r in recordings]
    impact = {k: hit[k] for k in ("ball_mass", "release_angle_deg", "impact_momentum", "hit_time")
              if k in hit}
    path.write_text(json.dumps(dict(measurement.record(), task=task, impact=impact, panels=panels),
                               indent=1, sort_keys=True, default=float) + "\n")


def docs_lines(root: Path, task: str = "biped") -> list[str]:
    """The newest published video record of ``task`` (``make video``, then ``make publish``):
    who filmed it, and how each panel's episode ended."""
    records = [json.loads(p.read_text()) for p in [root / f"video-{task}.json",
                                                   *sorted(root.glob(f"also/*/video-{task}.json"))]
               if p.exists()]
    if not records:
        return [f"(no video of {task} in the ledger yet: `make video`, then `make publish`)"]
    newest = max(records, key=lambda r: r["started_unix"])
    impact = newest.get("impact", {})
    lines = [provenance.sentence(newest, ":"), ""]
    if impact.get("impact_momentum") is not None:
        lines += [f"The ball ({impact['ball_mass']:g} kg, released {impact['release_angle_deg']:g}° "
                  f"above horizontal) hits at {impact['hit_time']:.2f} s with "
                  f"{impact['impact_momentum']:.1f} N·s; then, panel by panel:", ""]
    return lines + markdown_table(
        ["panel", "from", "end of its episode"],
        [[p["label"], f"`{p['source']}`" if p["source"] else "controller",
          f"falls at {p['fell_at_s']:.2f} s" if p["fell_at_s"] is not None
          else f"stands to {p['end_time_s']:.2f} s"] for p in newest["panels"]])


if __name__ == "__main__":
    sys.exit(main())
