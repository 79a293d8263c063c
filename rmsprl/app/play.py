"""``rmsprl-play <run dir>``: watch, evaluate and record a trained policy.

The env is rebuilt from the run's own ``run_config.yaml`` (its id, product MDP, episode cap and
layout), the policy loaded from ``policy.zip`` (a finished run) or from a checkpoint, and each
episode is run on a context: the run's own evaluation contexts by default (the same contexts,
and the same reset seeds, as its evaluations), or ``--context``. Each episode's success and
discounted return are printed; ``--video`` writes the frames (GIF with Pillow, MP4 with the
``video`` extra), the context's doors or flags drawn by the env.

    rmsprl-play outputs/two_door/rm_sprl/quick/seed1 --episodes 5 --video seed1.gif
    rmsprl-play outputs/swimmer/rm_sprl/quick/seed1/checkpoints/iteration_000040 --context 0 1.5
"""

from __future__ import annotations

import argparse
import importlib
import logging
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf

from rmsprl.errors import ConfigError
from rmsprl.extras import install_hint
from rmsprl.rundir import layout

log = logging.getLogger("rmsprl.app.play")
# The most episodes one call plays on a given context (the contexts are held in memory).
MAX_EPISODES = 10_000

# MuJoCo renders off screen through EGL unless told otherwise (no display on a server).
os.environ.setdefault("MUJOCO_GL", "egl")


class PlayError(Exception):
    """A request ``rmsprl-play`` refuses, in one line."""


@dataclass
class Episode:
    context: np.ndarray
    success: bool
    discounted_return: float
    steps: int


Policy = Callable[[np.ndarray], np.ndarray]


# -------------------------------------------------------------------- the run and its policy


def locate(path: Path) -> tuple[Path, Path | None]:
    """``(run directory, checkpoint or None)`` for a run directory or one of its checkpoints."""
    path = Path(path)
    if path.parent.name == layout.CHECKPOINTS_DIR:
        run_dir, checkpoint = path.parent.parent, path
    else:
        run_dir, checkpoint = path, None
    if not (run_dir / layout.RUN_CONFIG_FILE).is_file():
        raise PlayError(
            f"run dir: {path} holds no run (no {layout.RUN_CONFIG_FILE}); allowed: a run "
            f"directory (outputs/<case>/<teacher>/<budget>/seed<N>...) or one of its "
            f"{layout.CHECKPOINTS_DIR}/iteration_* folders"
        )
    if checkpoint is None and not (run_dir / layout.POLICY_FILE).is_file():
        newest = layout.checkpoint_directories(run_dir)
        if not newest:
            raise PlayError(f"run dir: {run_dir} has neither {layout.POLICY_FILE} nor a checkpoint")
        checkpoint = newest[-1]
        log.info("%s is not finished: playing its newest checkpoint, %s", run_dir, checkpoint.name)
    return run_dir, checkpoint


def read_config(run_dir: Path) -> DictConfig:
    """The run's composed config, its ``_target_``s checked against the app's allow-list."""
    from rmsprl import targets

    path = run_dir / layout.RUN_CONFIG_FILE
    try:
        recorded = yaml.safe_load(path.read_text())  # plain YAML: no tag builds an object
    except (OSError, yaml.YAMLError) as err:
        reason = str(err).splitlines()[0]
        raise PlayError(f"run dir: {path} is unreadable ({reason})") from None
    if not isinstance(recorded, dict):
        raise PlayError(f"run dir: {path} does not hold a config")
    if (where := _first_key(recorded, _is_interpolation)) is not None:
        raise PlayError(
            f"run dir: {path} holds an interpolation at {where} (a run records its config "
            "resolved: values only); allowed: a run_config.yaml the run wrote"
        )
    try:
        env_settings(recorded.get("env"))
    except PlayError as err:
        raise PlayError(f"run dir: {path} holds an env rmsprl does not make: {err}") from None
    cfg = OmegaConf.create(layout.with_current_targets(recorded))
    targets.check_config(cfg)
    return cfg


def _first_key(node: Any, hit: Callable[[Any], bool], where: str = "") -> str | None:
    """The first key under ``node`` (``where`` itself included) whose value ``hit`` holds."""
    if hit(node):
        return where
    if isinstance(node, dict):
        items = ((f"{where}.{k}" if where else str(k), v) for k, v in node.items())
    elif isinstance(node, list):
        items = ((f"{where}[{i}]", v) for i, v in enumerate(node))
    else:
        return None
    return next((found for key, v in items if (found := _first_key(v, hit, key)) is not None), None)


def _is_interpolation(value: Any) -> bool:
    return isinstance(value, str) and "${" in value


def _is_target_node(value: Any) -> bool:
    return isinstance(value, dict) and "_target_" in value


def _sb3_policy(path: Path, deterministic: bool) -> Policy:
    from stable_baselines3 import SAC

    model = SAC.load(path, device="cpu")
    return lambda obs: model.predict(obs, deterministic=deterministic)[0]


def _sbx_policy(path: Path, deterministic: bool) -> Policy:
    from rmsprl.learners.sbx_sac import SAC

    model = SAC.load(path)
    return lambda obs: model.predict(obs, deterministic=deterministic)[0]


def _batched_checkpoint_policy(
    cfg: DictConfig, checkpoint: Path, env: Any, deterministic: bool
) -> Policy:
    from hydra.utils import instantiate

    from rmsprl.learners.batched_sac import SeedView
    from rmsprl.loop.seed_group import read_seed_state
    from rmsprl.rundir.checkpoint import read_checkpoint

    learner = instantiate(cfg.learner)(
        observation_space=env.observation_space,
        action_space=env.action_space,
        n_seeds=1,
        seeds=[int(cfg.seed)],
    )
    learner.load_seed_state_dicts([read_seed_state(read_checkpoint(checkpoint))])
    seed = SeedView(learner, 0)
    return lambda obs: seed.predict(obs, deterministic=deterministic)[0]


def load_policy(
    cfg: DictConfig, run_dir: Path, checkpoint: Path | None, env: Any, deterministic: bool
) -> Policy:
    """The run's policy: ``policy.zip`` (an SB3 or sbx SAC zip) or the checkpoint's learner."""
    target = cfg.learner._target_
    if target == "rmsprl.learners.batched_sac.from_policy_kwargs":  # policy.zip is SB3's layout
        if checkpoint is not None:
            return _batched_checkpoint_policy(cfg, checkpoint, env, deterministic)
        return _sb3_policy(run_dir / layout.POLICY_FILE, deterministic)
    loaders = {"stable_baselines3.SAC": _sb3_policy, "rmsprl.learners.sbx_sac.SAC": _sbx_policy}
    if target not in loaders:
        raise PlayError(f"learner._target_: {target!r} has no loader; allowed: {sorted(loaders)}")
    path = layout.POLICY_FILE if checkpoint is None else None
    zip_path = run_dir / path if path else checkpoint / "learner.zip"
    return loaders[target](zip_path, deterministic)


def make_env(recorded: DictConfig, render_mode: str | None = None) -> Any:
    """The run's env, made by ``gymnasium.make`` from its recorded id and keyword values.

    No recorded node is instantiated (:func:`env_settings` decides what may be made).
    """
    import gymnasium

    env_id, kwargs = env_settings(OmegaConf.to_container(recorded, resolve=False))
    return gymnasium.make(env_id, render_mode=render_mode, **kwargs)


def env_settings(node: Any) -> tuple[str, dict[str, Any]]:
    """``(id, keyword values)`` of a recorded env node, or a :class:`PlayError`: the id must be
    one of rmsprl's registered env ids, every other value plain data (no ``_target_``), so a
    ``run_config.yaml`` can only choose among the project's envs and their settings."""
    import gymnasium

    import rmsprl  # noqa: F401  (registers the env ids)

    ids = sorted(name for name in gymnasium.registry if name.startswith("rmsprl/"))
    if not isinstance(node, dict) or node.get("_target_") != "gymnasium.make":
        target = node.get("_target_") if isinstance(node, dict) else node
        raise PlayError(f"env._target_: got {target!r}; allowed: 'gymnasium.make'")
    if node.get("id") not in ids:
        raise PlayError(f"env.id: got {node.get('id')!r}; allowed: one of {ids}")
    from rmsprl.targets import HYDRA_KEYS

    kwargs = {key: value for key, value in node.items() if key not in HYDRA_KEYS}
    if (where := _first_key(kwargs, _is_target_node, "env")) is not None:
        raise PlayError(f"{where}: got a node with a _target_; allowed: plain values")
    return kwargs.pop("id"), kwargs


# ---------------------------------------------------------------------------- the episodes


def contexts_to_play(
    cfg: DictConfig, context_space: Any, episodes: int, given: Sequence[float] | None
) -> np.ndarray:
    """``given`` (checked against the context space), or the run's first ``episodes``
    evaluation contexts (drawn as :class:`rmsprl.loop.evaluation.Evaluator` draws them)."""
    low, high = context_space.low.astype(np.float64), context_space.high.astype(np.float64)
    if given is not None:
        context = np.asarray(given, dtype=np.float64)
        outside = np.any(context < low) or np.any(context > high)
        if context.shape != low.shape or not np.all(np.isfinite(context)) or outside:
            raise PlayError(
                f"--context: got {list(given)}; allowed: {low.size} numbers within "
                f"[{', '.join(map(str, low))}] .. [{', '.join(map(str, high))}]"
            )
        return np.repeat(context[None], episodes, axis=0)
    from hydra.utils import instantiate

    from rmsprl.loop.evaluation import evaluation_contexts

    if episodes > int(cfg.evaluation.episodes):
        raise PlayError(
            f"--episodes: got {episodes}; allowed: 1 to {int(cfg.evaluation.episodes)}, the "
            "run's evaluation contexts (or any number up to "
            f"{MAX_EPISODES} with --context)"
        )
    target = instantiate(cfg.case.target)
    drawn = evaluation_contexts(
        target, context_space, int(cfg.evaluation.episodes), int(cfg.evaluation.seed)
    )
    return drawn[:episodes]


def play(
    env: Any,
    policy: Policy,
    contexts: np.ndarray,
    gamma: float,
    first_seed: int,
    on_frame: Callable[[Callable[[], np.ndarray], int, np.ndarray], None] | None = None,
) -> list[Episode]:
    """One episode per context, reset with seed ``first_seed + i`` (the evaluation's).

    ``on_frame`` is given, at each frame, the env's ``render`` (to call for the frames it keeps),
    the episode's index and its context.
    """
    played = []
    for i, context in enumerate(contexts):
        obs, _ = env.reset(seed=first_seed + i, options={"context": context})
        total, discount, steps, info = 0.0, 1.0, 0, {}
        done = False
        while not done:
            if on_frame is not None:
                on_frame(env.render, i, context)
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            total += discount * float(reward)
            discount *= gamma
            steps += 1
            done = terminated or truncated
        if on_frame is not None:
            on_frame(env.render, i, context)
        played.append(Episode(context, bool(info.get("success")), total, steps))
    return played


# ------------------------------------------------------------------------------- the video


# What MuJoCo's off-screen rendering needs, by MUJOCO_GL: the module and the Debian packages.
GL_BACKENDS = {
    "egl": ("mujoco.egl", "libegl1 libegl-mesa0 libgl1-mesa-dri"),
    "osmesa": ("mujoco.osmesa", "libosmesa6"),
    "glfw": ("mujoco.glfw", "libglfw3 (and a display)"),
}


def check_offscreen_rendering() -> None:
    """Refuse ``--video`` of a MuJoCo env in one line, before any episode, where MuJoCo cannot
    open an off-screen GL context (no EGL library, say), instead of the ~70-line traceback
    Gymnasium's viewer ends in."""
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend not in GL_BACKENDS:
        raise PlayError(f"MUJOCO_GL: got {backend!r}; allowed: {', '.join(GL_BACKENDS)}")
    module, packages = GL_BACKENDS[backend]
    try:
        context = importlib.import_module(module).GLContext(64, 64)
        context.make_current()
        context.free()
    except Exception as err:  # the GL libraries' errors: ImportError, RuntimeError, OSError, …
        reason = (str(err).splitlines() or [type(err).__name__])[0]
        raise PlayError(
            f"--video: MuJoCo cannot render off screen with MUJOCO_GL={backend} ({reason}); "
            f"install {packages} (Debian), or try MUJOCO_GL=osmesa with libosmesa6"
        ) from None


class VideoWriter:
    """Frames with a caption (episode, context), written as GIF (Pillow) or MP4 (imageio)."""

    def __init__(self, path: Path, fps: float, every: int) -> None:
        self.check(path)
        self.path, self.fps, self.every = path, fps, max(1, every)
        self.frames: list[np.ndarray] = []
        self._count = 0

    @staticmethod
    def check(path: Path) -> None:
        """Refuse, in one line, a path this writer cannot write (before any work starts)."""
        suffix = path.suffix.lower()
        if suffix not in (".gif", ".mp4"):
            raise PlayError(f"--video: got {str(path)!r}; allowed: a .gif or .mp4 path")
        existing = path.absolute()
        while not existing.exists():
            existing = existing.parent
        if path.is_dir() or (existing != path.absolute() and not existing.is_dir()):
            raise PlayError(f"--video: got {str(path)!r}; allowed: a file path in a directory")
        if not os.access(existing, os.W_OK):
            raise PlayError(f"--video: {str(existing)!r} is not writable by this user")
        if suffix == ".mp4":
            try:
                import imageio.v3  # noqa: F401
                import imageio_ffmpeg  # noqa: F401
            except ImportError:
                raise PlayError(
                    f"--video: an .mp4 needs the video extra ({install_hint('video')}); "
                    "a .gif needs nothing more"
                ) from None

    def add(self, render: Callable[[], np.ndarray], episode: int, context: np.ndarray) -> None:
        """Keep every ``every``-th frame; only those are rendered."""
        self._count += 1
        if (self._count - 1) % self.every:
            return
        from PIL import Image, ImageDraw

        image = Image.fromarray(np.ascontiguousarray(render()))
        caption = f"episode {episode + 1}  context ({', '.join(f'{c:.2f}' for c in context)})"
        ImageDraw.Draw(image).text((6, 4), caption, fill=(255, 255, 255), stroke_width=2,
                                   stroke_fill=(0, 0, 0))  # fmt: skip
        self.frames.append(np.asarray(image))

    def write(self) -> None:
        try:
            self._write()
        except OSError as err:
            raise PlayError(
                f"--video: cannot write {str(self.path)!r} ({err.strerror or err})"
            ) from None

    def _write(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(f) for f in self.frames]
            images[0].save(
                self.path, save_all=True, append_images=images[1:],
                duration=round(1000 / self.fps), loop=0,
            )  # fmt: skip
        else:
            import imageio.v3 as iio

            iio.imwrite(self.path, np.stack(self.frames), fps=self.fps, plugin="FFMPEG")


# ------------------------------------------------------------------------------ the command


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="rmsprl-play",
        description="Roll out a trained policy of an rmsprl run: success and discounted return "
        "per episode, and optionally a video.",
    )
    parser.add_argument("run", type=Path, help="a run directory, or one of its checkpoints")
    parser.add_argument("--episodes", type=int, default=5, help="episodes (default 5)")
    parser.add_argument("--context", type=float, nargs="+", help="one context for every episode")
    parser.add_argument("--video", type=Path, help="write the episodes to a .gif or .mp4")
    parser.add_argument("--fps", type=float, default=None, help="video frames per second")
    parser.add_argument("--frame-every", type=int, default=1, help="keep every n-th frame")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--deterministic", action="store_true", help="the policy's mean action")
    mode.add_argument("--stochastic", action="store_true", help="sample the policy's actions")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("OpenGL").setLevel(logging.WARNING)  # as the app: no start-up chatter
    try:
        if args.episodes < 1 or (args.context is not None and args.episodes > MAX_EPISODES):
            raise PlayError(
                f"--episodes: got {args.episodes}; allowed: 1 to {MAX_EPISODES} with "
                "--context, else up to the run's evaluation episodes"
            )
        if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
            raise PlayError(f"--fps: got {args.fps}; allowed: a number > 0")
        if args.frame_every < 1:
            raise PlayError(f"--frame-every: got {args.frame_every}; allowed: an integer >= 1")
        if args.video is not None:
            VideoWriter.check(args.video)
        run_dir, checkpoint = locate(args.run)
        cfg = read_config(run_dir)
        episodes = _play(cfg, run_dir, checkpoint, args)
    except (PlayError, ConfigError) as err:
        print(f"rmsprl-play: {err}", file=sys.stderr)
        return 2
    successes = sum(e.success for e in episodes)
    returns = np.array([e.discounted_return for e in episodes])
    log.info(
        "%d episodes: success %d/%d (%.0f %%), discounted return mean %.4g (min %.4g, max %.4g)",
        len(episodes), successes, len(episodes), 100 * successes / len(episodes),
        returns.mean(), returns.min(), returns.max(),
    )  # fmt: skip
    return 0


def _play(cfg: DictConfig, run_dir: Path, checkpoint: Path | None, args: Any) -> list[Episode]:
    deterministic = (
        True
        if args.deterministic
        else False
        if args.stochastic
        else bool(cfg.evaluation.deterministic)
    )
    from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

    env = make_env(cfg.env, render_mode="rgb_array" if args.video else None)
    if args.video and isinstance(getattr(env.unwrapped, "inner", None), MujocoEnv):
        check_offscreen_rendering()
    policy = load_policy(cfg, run_dir, checkpoint, env, deterministic)
    contexts = contexts_to_play(cfg, env.unwrapped.context_space, args.episodes, args.context)
    source = checkpoint.name if checkpoint is not None else layout.POLICY_FILE
    log.info(
        "%s (%s), %s actions, %d episodes on %s", run_dir, source,
        "deterministic" if deterministic else "stochastic", len(contexts),
        "the given context" if args.context else "the run's evaluation contexts",
    )  # fmt: skip
    video = None
    if args.video:
        fps = args.fps or env.metadata.get("render_fps") or 30
        video = VideoWriter(args.video, fps / max(1, args.frame_every), args.frame_every)
    episodes = play(env, policy, contexts, float(cfg.case.gamma), int(cfg.evaluation.seed),
                    video.add if video else None)  # fmt: skip
    env.close()
    for i, e in enumerate(episodes, 1):
        log.info(
            "episode %d | context (%s) | success %s | discounted return %.4g | %d steps",
            i, ", ".join(f"{c:.3f}" for c in e.context), "yes" if e.success else "no",
            e.discounted_return, e.steps,
        )  # fmt: skip
    if video is not None:
        video.write()
        log.info("video: %s (%d frames)", args.video, len(video.frames))
    return episodes


if __name__ == "__main__":
    sys.exit(main())
