"""Offscreen rendering on the CPU: GL backend selection and still frames of a World."""

from __future__ import annotations

import os
import sys

import numpy as np

from telescale.errors import TelescaleError

__all__ = [
    "VIEWS",
    "GLUnavailable",
    "StateLog",
    "TrialRenderer",
    "VideoWriter",
    "ensure_gl",
    "render_still",
    "render_video",
]

VIEWS = ("operator", "truth", "stereo", "split")

_BACKENDS = ("egl", "osmesa")
_APT_HINT = "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri (egl) or libosmesa6 (osmesa)"


class GLUnavailable(TelescaleError, RuntimeError):
    """No offscreen OpenGL backend works on this machine."""


_checked: str | None = None


def ensure_gl() -> str:
    """Choose an offscreen backend (egl, then osmesa) unless MUJOCO_GL is set, and check that it
    works; raise GLUnavailable naming the apt packages when it does not.

    MuJoCo reads MUJOCO_GL once, when it is imported: call this before anything imports mujoco
    (the scripts do, before they simulate). Importing telescale never changes the environment.
    """
    global _checked
    if _checked:
        return _checked
    if "mujoco" not in sys.modules:
        from telescale._gl import choose_backend

        choose_backend()
    backend = os.environ.get("MUJOCO_GL", "")
    if backend not in _BACKENDS + ("glfw", "glx"):
        raise GLUnavailable(
            f"no offscreen OpenGL backend (MUJOCO_GL={backend!r}; tried egl, osmesa; with mujoco "
            f"already imported, set MUJOCO_GL before importing it): {_APT_HINT}"
        )
    import mujoco

    try:
        from mujoco.rendering.classic import gl_context

        loaded = getattr(gl_context, "_MUJOCO_GL", backend)
    except ImportError:  # pragma: no cover - other mujoco layouts
        loaded = backend
    if loaded != backend:
        raise GLUnavailable(
            f"mujoco was imported with MUJOCO_GL={loaded or 'glfw'!r}, not {backend!r}: call "
            f"telescale.render.ensure_gl() before importing mujoco, or set MUJOCO_GL={backend}"
        )
    try:
        m = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><geom size='1'/></worldbody></mujoco>"
        )
        r = mujoco.Renderer(m, 8, 8)
        r.render()
        r.close()
    except Exception as e:  # noqa: BLE001 - any GL failure means the same thing to the user
        raise GLUnavailable(
            f"offscreen rendering with MUJOCO_GL={backend} failed ({e}): {_APT_HINT}"
        ) from None
    _checked = backend
    return backend


def render_still(
    world, camera: str = "endoscope", width: int = 1280, height: int = 720
) -> np.ndarray:
    """One RGB frame (height, width, 3) of the world's current state from a named camera."""
    ensure_gl()
    import mujoco

    renderer = mujoco.Renderer(world.model, height, width)
    try:
        renderer.update_scene(world.data, camera)
        return renderer.render().copy()
    finally:
        renderer.close()


# -- trial videos -----------------------------------------------------------------------------------


class StateLog:
    """What a trial recorded at each camera frame, enough to redraw every frame.

    Arrays (one row per camera frame k, captured at ``t[k]``): ``qpos`` (the full MuJoCo state that
    rendering needs), ``scale`` (per arm: total master-to-slave scale in force), ``errors`` (the
    weighted error so far), ``seen`` (the index of the frame on the operator's screen; a log
    without it is of the ideal link: ``k - h_fb``), ``ghost`` (with a predictive display, per arm
    the ghost's tip drawn over the operator's view; else None). Plus the trial's ``config`` (dict), its
    ``episodes`` (list of dicts) and ``feedback_frames`` (h_fb, the operator's lag in frames).
    """

    def __init__(
        self,
        t,
        qpos,
        scale,
        errors,
        config: dict,
        episodes: list[dict],
        feedback_frames: int,
        seen=None,
        ghost=None,
    ):
        self.t = np.asarray(t, dtype=float)
        self.qpos = np.asarray(qpos, dtype=float)
        self.scale = np.asarray(scale, dtype=float)
        self.errors = np.asarray(errors, dtype=float)
        self.config = config
        self.episodes = episodes
        self.feedback_frames = int(feedback_frames)
        k = np.arange(len(self.t))
        ideal = np.maximum(k - self.feedback_frames, 0)
        self.seen = ideal if seen is None else np.asarray(seen, dtype=int)
        self.ghost = None if ghost is None else np.asarray(ghost, dtype=float)  # (frames, arms, 3)

    def __len__(self) -> int:
        return len(self.t)

    @classmethod
    def from_npz(cls, path: str) -> StateLog:
        """Load from a trial's .npz log (written by run_trial.py --log). Anything that is not
        such a log, whole and of consistent shapes, is a one-line ConfigError naming the file."""
        import json
        import zipfile
        import zlib

        from telescale.errors import ConfigError

        need = (
            "frame_t",
            "frame_qpos",
            "frame_scale",
            "frame_errors",
            "config",
            "episodes",
            "feedback_frames",
        )

        def bad(why: str) -> ConfigError:
            return ConfigError(f"log {path!r} is not a trial log: {why}")

        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in need if k not in z.files]
                if missing:
                    raise ConfigError(
                        f"log {path!r} lacks {missing}: record it with run_trial.py --log"
                    )
                arrays = {k: z[k] for k in z.files}  # reads (and CRC-checks) every member
        except ConfigError:
            raise
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as e:
            raise bad(f"{e.__class__.__name__} while reading it as .npz") from None
        try:
            config = json.loads(str(arrays["config"]))
            episodes = json.loads(str(arrays["episodes"]))
            feedback = int(arrays["feedback_frames"])
        except (ValueError, TypeError):
            raise bad(
                "its config, episodes or feedback_frames member is not what a trial writes"
            ) from None
        if not isinstance(config, dict) or not isinstance(episodes, list):
            raise bad("its config is not a JSON object or its episodes not a JSON list")
        t, qpos = arrays["frame_t"], arrays["frame_qpos"]
        n = len(t) if t.ndim == 1 else -1
        shapes = {
            "frame_t": (t, (n,)),
            "frame_qpos": (qpos, (n, qpos.shape[-1] if qpos.ndim == 2 else -1)),
            "frame_scale": (arrays["frame_scale"], (n, 2)),
            "frame_errors": (arrays["frame_errors"], (n,)),
        }
        if "frame_seen" in arrays:
            shapes["frame_seen"] = (arrays["frame_seen"], (n,))
        if "frame_ghost" in arrays:
            shapes["frame_ghost"] = (arrays["frame_ghost"], (n, 2, 3))
        for name, (a, shape) in shapes.items():
            if n < 1 or a.shape != shape or a.dtype.kind not in "fiu" or not np.isfinite(a).all():
                raise bad(f"{name} has shape {a.shape}, expected {shape} of finite numbers")
        return cls(
            t,
            qpos,
            arrays["frame_scale"],
            arrays["frame_errors"],
            config,
            episodes,
            feedback,
            arrays.get("frame_seen"),
            arrays.get("frame_ghost"),
        )


_LABEL = {
    "touch_peg": "touch peg",
    "touch_ground": "touch ground",
    "stretch_handoff": "stretch hand-off",
    "drop_ring": "drop ring",
    "stretch_on_peg": "stretch on peg",
    "move_peg": "move peg",
    "knock_down_peg": "knock down peg",
}


class TrialRenderer:
    """Draw the frames of a logged trial in one of the views, with a heads-up overlay."""

    def __init__(
        self,
        log: StateLog,
        view: str = "operator",
        width: int = 1280,
        height: int = 720,
        hud: bool = True,
        antialias: bool = False,
    ) -> None:
        from telescale.errors import ConfigError

        if view not in VIEWS:
            raise ConfigError(f"view={view!r} is invalid: expected one of {', '.join(VIEWS)}")
        if width < 64 or height < 48 or width > 3840 or height > 2160:
            raise ConfigError(f"size={width}x{height} is invalid: expected 64x48 .. 3840x2160")
        ensure_gl()
        import mujoco

        from telescale.world import World

        self.log = log
        self.view = view
        self.width, self.height = width, height
        self.hud = hud
        world = World()
        self.model, self.data = world.model, world.data
        self.model.vis.quality.offsamples = 4 if antialias else 0
        halves = view in ("stereo", "split")
        self.panel_w = width // 2 if halves else width
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, self.panel_w)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
        self._renderer = mujoco.Renderer(self.model, height, self.panel_w)
        self._mujoco = mujoco

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> TrialRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _panel(self, k: int, camera: str, ghost_at: int | None = None) -> np.ndarray:
        mj = self._mujoco
        k = min(max(k, 0), len(self.log) - 1)
        self.data.qpos[:] = self.log.qpos[k]
        mj.mj_kinematics(self.model, self.data)
        mj.mj_camlight(self.model, self.data)
        self._renderer.update_scene(self.data, camera)
        if ghost_at is not None and self.log.ghost is not None:
            self._draw_ghosts(self.log.ghost[min(max(ghost_at, 0), len(self.log) - 1)])
        return self._renderer.render()

    def _draw_ghosts(self, tips: np.ndarray) -> None:
        """The predictive display's ghosts: a translucent green shaft end and tip per arm, at the
        commanded tip, along the line to the arm's remote centre (drawn only, never simulated)."""
        mj = self._mujoco
        scn = self._renderer.scene
        rgba = np.array([0.2, 1.0, 0.35, 0.45], dtype=np.float32)
        for tip, arm in zip(tips, ("left", "right"), strict=True):
            if scn.ngeom + 2 > scn.maxgeom:
                return
            rcm = self.data.body(f"psm_{arm}/rcm").xpos
            axis = rcm - tip
            top = tip + 0.03 * axis / max(float(np.linalg.norm(axis)), 1e-9)
            g = scn.geoms[scn.ngeom]
            mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), rgba)  # fmt: skip
            mj.mjv_connector(g, mj.mjtGeom.mjGEOM_CAPSULE, 0.0022, tip, top)
            scn.ngeom += 1
            g = scn.geoms[scn.ngeom]
            mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_SPHERE, np.array([0.0028, 0, 0]), tip,
                            np.eye(3).ravel(), rgba)  # fmt: skip
            scn.ngeom += 1

    def frame(self, k: int) -> np.ndarray:
        """RGB frame k (height, width, 3): the view at camera frame k."""
        seen = int(self.log.seen[min(max(k, 0), len(self.log) - 1)])  # the operator's frame
        # A predictive display draws the ghosts of frame k (now) over the delayed frame.
        if self.view == "operator":
            img = self._panel(seen, "endoscope", ghost_at=k)
        elif self.view == "truth":
            img = self._panel(k, "endoscope")
        elif self.view == "stereo":
            img = np.concatenate(
                [
                    self._panel(seen, "endoscope_left", ghost_at=k),
                    self._panel(seen, "endoscope_right", ghost_at=k),
                ],
                axis=1,
            )
        else:
            img = np.concatenate(
                [self._panel(seen, "endoscope", ghost_at=k), self._panel(k, "endoscope")], axis=1
            )
        if img.shape[1] != self.width:  # odd widths: pad the last column
            img = np.pad(img, ((0, 0), (0, self.width - img.shape[1]), (0, 0)), mode="edge")
        img = np.ascontiguousarray(img)
        if self.hud:
            self._overlay(img, k)
        return img

    def _overlay(self, img: np.ndarray, k: int) -> None:
        import cv2

        log = self.log
        k = min(max(k, 0), len(log) - 1)
        t = log.t[k]
        cfg = log.config
        s = cfg["scaling"]
        mode = f"constant c={s['scale']:g}" if s["mode"] == "constant" else s["mode"]
        scale = log.scale[k]
        white, red = (255, 255, 255), (255, 110, 90)
        lines = [
            (
                f"t {t:6.2f} s   {mode}   delay {cfg['delay_ms']:g} ms"
                + ("   predictive display" if cfg.get("display") == "predictive" else ""),
                white,
            ),
            (f"scale  L {scale[0]:.3f}   R {scale[1]:.3f}", white),
            (f"weighted error {int(log.errors[k])}", white),
        ]
        for e in log.episodes:  # each error as it happens, shown for two seconds
            if e["start"] <= t < e["start"] + 2.0:
                lines.append((f"{_LABEL.get(e['kind'], e['kind'])} +{e['weight']}", red))
        fs = max(0.3, min(self.height / 900, self.width / 1600))
        th = 1 if fs < 0.7 else 2
        font = cv2.FONT_HERSHEY_SIMPLEX
        step = cv2.getTextSize("Ag", font, fs, th)[0][1] * 1.8
        width = max(cv2.getTextSize(text, font, fs, th)[0][0] for text, _ in lines)
        self._panel_box(img, 6, 4, width + 14, round(step * len(lines) + step * 0.4))
        y = step
        for text, colour in lines:
            cv2.putText(img, text, (12, round(y)), font, fs, colour, th, cv2.LINE_AA)
            y += step
        if self.view in ("split", "stereo"):
            names = (
                ("operator (delayed)", "truth")
                if self.view == "split"
                else ("left eye", "right eye")
            )
            for i, name in enumerate(names):
                x = i * self.panel_w + 12
                w = cv2.getTextSize(name, font, fs, th)[0][0]
                self._panel_box(
                    img, x - 6, round(self.height - 6 - step), w + 14, round(step * 1.1)
                )
                cv2.putText(img, name, (x, self.height - 12), font, fs, white, th, cv2.LINE_AA)

    @staticmethod
    def _panel_box(img: np.ndarray, x: int, y: int, w: int, h: int) -> None:
        """Darken a rectangle (60 %) so text reads on any background."""
        y0, y1 = max(0, y), min(img.shape[0], y + h)
        x0, x1 = max(0, x), min(img.shape[1], x + w)
        region = img[y0:y1, x0:x1]
        region[:] = (region * 0.4).astype(img.dtype)


class VideoWriter:
    """MP4 writer: H.264 through imageio-ffmpeg's bundled ffmpeg, else OpenCV's mp4v. Written to a
    temporary file and renamed on close, so a video is never left half written."""

    def __init__(
        self, path: str, width: int, height: int, fps: float = 30.0, crf: int = 20
    ) -> None:
        import tempfile

        self.path = path
        directory = os.path.dirname(os.path.abspath(path))
        os.makedirs(directory, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".mp4")
        os.close(fd)
        self.codec = "h264"
        self._cv = None
        try:
            import imageio_ffmpeg

            self._gen = imageio_ffmpeg.write_frames(
                self._tmp,
                (width, height),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=1,
                output_params=["-crf", str(crf), "-preset", "veryfast"],
            )
            self._gen.send(None)
        except Exception:  # noqa: BLE001 - any ffmpeg problem: fall back to OpenCV
            import cv2

            self.codec = "mp4v"
            self._gen = None
            self._cv = cv2.VideoWriter(
                self._tmp, cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height)
            )

    def write(self, frame: np.ndarray) -> None:
        """Append one RGB frame."""
        if self._gen is not None:
            self._gen.send(np.ascontiguousarray(frame))
        else:
            import cv2

            self._cv.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        """Finish the file and move it into place."""
        if self._gen is not None:
            self._gen.close()
        else:
            self._cv.release()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self._tmp, 0o644 & ~umask)
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Drop the partial file."""
        try:
            if self._gen is not None:
                self._gen.close()
            elif self._cv is not None:
                self._cv.release()
        finally:
            if os.path.exists(self._tmp):
                os.unlink(self._tmp)


def render_video(
    log: StateLog,
    path: str,
    view: str = "operator",
    width: int = 1280,
    height: int = 720,
    antialias: bool = False,
    frames: range | None = None,
    crf: int = 20,
) -> int:
    """Render a logged trial to an MP4 at 30 FPS of simulated time; return the frame count.

    ``crf`` is the H.264 quality (lower is better and larger; 20 is visually lossless here)."""
    from telescale.errors import ConfigError

    with TrialRenderer(log, view, width, height, antialias=antialias) as r:
        if log.qpos.shape[1] != r.model.nq:  # before the video file is begun
            raise ConfigError(
                f"log frame_qpos has {log.qpos.shape[1]} values a frame: this scene has "
                f"{r.model.nq} (a log of another scene, or damaged)"
            )
        writer = VideoWriter(path, width, height, fps=30.0, crf=crf)
        n = 0
        try:
            for k in frames if frames is not None else range(len(log)):
                writer.write(r.frame(k))
                n += 1
        except BaseException:
            writer.abort()
            raise
        writer.close()
    return n
