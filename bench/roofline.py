"""How close a seed group's training call comes to what this core's matrix products allow.

    python bench/roofline.py [two_door] [swimmer] [halfcheetah] [--n-seeds 10] [--repeats 3]
                             [--quick]

For each case, the group's learner as the app builds it (``learner=batched_sac``: the case's
networks, batch size and seed axis; ``--n-seeds`` seeds) and:

- **the FLOPs of one gradient step**, counted from the shapes: every ``dot_general`` of one
  seed's update (``jax.make_jaxpr`` of the learner's ``gradient_step``, forward, backward and
  target networks), 2·batch·m·n·k each; XLA's own count of the whole step (its cost
  analysis, elementwise operations included) is printed beside it. A training call does one
  step per lane (the group's seeds, and with ``vmap`` the padding up to a multiple of its
  lanes).
- **the best rate of this core at those products**: each product's shape timed as a batch
  of ``lanes`` (one per seed, as the call runs them; repeated to a millisecond or more) with
  OpenBLAS (numpy's ``matmul``), torch's ``bmm`` and XLA (a jitted ``einsum``), each on one
  thread and the process on one core (``common.one_core``); the fastest library per shape.
  The roofline is the products' FLOPs over the sum of their best times: what the call would
  take if it did nothing but its matrix products at the best rate measured for each.
- **the achieved rate**: the products' FLOPs of a training call over its measured time (the
  jitted call alone, minibatch sampling and gathering included).

``seed_group_roofline_share_case<k>`` is achieved ÷ roofline (median over ``--repeats``
alternations of the call and the library timings); ``seed_group_roofline_gflops_case<k>``,
``seed_group_train_gflops_case<k>`` the two rates, ``seed_group_step_mflop_case<k>`` the
counted FLOPs of one seed's step, and the best library per shape is listed in the log.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from common import Figure, load_config, one_core, parse_args, per_case, print_figures
from hydra.utils import instantiate

import rmsprl  # noqa: F401  (registers the env ids)

CASES = ("two_door", "swimmer", "halfcheetah")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}
FULL = {"n_seeds": 10, "repeats": 3, "min_ms": 20}
QUICK = {"n_seeds": 2, "repeats": 1, "min_ms": 1}


@dataclass(frozen=True)
class Product:
    """One matrix product of the step: ``batch`` products of [m, k] × [k, n]."""

    batch: int
    m: int
    k: int
    n: int

    @property
    def flops(self) -> int:
        return 2 * self.batch * self.m * self.k * self.n


def products(jaxpr) -> Iterator[Product]:
    """Every ``dot_general`` of a jaxpr and of the jaxprs inside it, by its operands' shapes."""
    for eqn in jaxpr.eqns:
        if eqn.primitive.name == "dot_general":
            (lhs_contract, rhs_contract), (lhs_batch, rhs_batch) = eqn.params["dimension_numbers"]
            lhs, rhs = (v.aval.shape for v in eqn.invars)
            batch = math.prod(lhs[d] for d in lhs_batch)
            k = math.prod(lhs[d] for d in lhs_contract)
            m = math.prod(s for d, s in enumerate(lhs) if d not in (*lhs_contract, *lhs_batch))
            n = math.prod(s for d, s in enumerate(rhs) if d not in (*rhs_contract, *rhs_batch))
            yield Product(batch, m, k, n)
        for param in eqn.params.values():
            for inner in param if isinstance(param, list | tuple) else [param]:
                inner = getattr(inner, "jaxpr", inner)
                if hasattr(inner, "eqns"):
                    yield from products(inner)


def make_group(case: str, n_seeds: int):
    cfg = load_config(f"case={case}", "budget=paper", "learner=batched_sac")
    env = gym.make(cfg.env.id, product=True)
    make = instantiate(cfg.learner)
    seeds = list(range(n_seeds))
    learner = make(env.observation_space, env.action_space, n_seeds=n_seeds, seeds=seeds)
    rng = np.random.default_rng(0)
    for _ in range(2 * learner.batch_size):  # something to sample
        obs = rng.normal(size=(n_seeds, learner.obs_dim)).astype(np.float32)
        actions = rng.uniform(
            env.action_space.low, env.action_space.high, (n_seeds, learner.act_dim)
        )
        learner.store(
            obs, actions, np.zeros(n_seeds), obs, np.zeros(n_seeds, bool), np.zeros(n_seeds, bool)
        )
    return learner


def step_products(learner) -> tuple[list[Product], float]:
    """The products of one seed's gradient step and XLA's FLOP count of the whole step."""
    import jax

    one = jax.tree.map(lambda x: x[0], learner._state)
    width = learner.batch_size
    batch = (
        np.zeros((width, learner.obs_dim), np.float32),
        np.zeros((width, learner.act_dim), np.float32),
        np.zeros(width, np.float32),
        np.zeros((width, learner.obs_dim), np.float32),
        np.zeros(width, np.float32),
    )
    key = learner._keys["train"][0]
    step = learner._fn.gradient_step
    found = list(products(jax.make_jaxpr(step)(one, key, batch).jaxpr))
    cost = jax.jit(step).lower(one, key, batch).compile().cost_analysis()
    cost = cost[0] if isinstance(cost, list) else cost
    return found, float(cost["flops"])


def timed(run: Callable[[], object], min_ms: float) -> float:
    """Seconds per call of ``run``: the best of 5 rounds of enough calls for ``min_ms``."""
    run()
    calls, start = 1, time.perf_counter()
    run()
    once = max(time.perf_counter() - start, 1e-7)
    calls = max(1, math.ceil(min_ms / 1e3 / once))
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(calls):
            run()
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def library_times(shape: Product, lanes: int, min_ms: float) -> dict[str, float]:
    """Seconds per product of ``shape`` with each library, ``lanes`` products per call, each
    library on one thread."""
    import jax
    import jax.numpy as jnp
    from threadpoolctl import threadpool_limits

    rng = np.random.default_rng(0)
    count = lanes * shape.batch
    a = rng.normal(size=(count, shape.m, shape.k)).astype(np.float32)
    b = rng.normal(size=(count, shape.k, shape.n)).astype(np.float32)
    out = np.empty((count, shape.m, shape.n), np.float32)
    ta, tb, tout = torch.from_numpy(a), torch.from_numpy(b), torch.from_numpy(out)
    xla = jax.jit(lambda x, y: jnp.einsum("bmk,bkn->bmn", x, y))
    ja, jb = jnp.asarray(a), jnp.asarray(b)
    runs = {
        "openblas": lambda: np.matmul(a, b, out=out),
        "torch": lambda: torch.bmm(ta, tb, out=tout),
        "xla": lambda: xla(ja, jb).block_until_ready(),
    }
    with threadpool_limits(limits=1):  # OpenBLAS's threads
        return {name: timed(run, min_ms) / count for name, run in runs.items()}


def train_seconds(learner, min_ms: float) -> float:
    """Seconds per training call (the jitted call alone, one gradient step per lane)."""
    import jax

    fn, state, keys, buffer = learner._fn, learner._state, learner._keys["train"], learner._buffer
    sizes = {"upper": learner.buffer_fill, "n_steps": 1, "batch_size": learner.batch_size}
    return timed(lambda: jax.block_until_ready(fn.train(state, keys, buffer, **sizes)), min_ms)


def measure(args: argparse.Namespace) -> list[Figure]:
    return per_case(args, measure_case)


def measure_case(args: argparse.Namespace, case: str) -> list[Figure]:
    learner = make_group(case, args.n_seeds)
    found, xla_flops = step_products(learner)
    lanes = learner.n_lanes if learner.seed_axis == "vmap" else 1
    shapes: dict[Product, int] = {}
    for p in found:
        unit = Product(1, p.m, p.k, p.n)
        shapes[unit] = shapes.get(unit, 0) + p.batch
    step_flops = sum(p.flops for p in found)
    call_flops = step_flops * learner.n_lanes
    label = LABELS[case]
    roof, achieved, shares = [], [], []
    best_library: dict[Product, str] = {}
    for _ in range(args.repeats):
        best_seconds = 0.0
        for shape, count in shapes.items():
            times = library_times(shape, lanes, args.min_ms)
            name = min(times, key=times.get)
            best_library[shape] = name
            best_seconds += count * times[name] * learner.n_lanes
        seconds = train_seconds(learner, args.min_ms)
        roof.append(call_flops / best_seconds / 1e9)
        achieved.append(call_flops / seconds / 1e9)
        shares.append(achieved[-1] / roof[-1])
    print(
        f"  {case}: {len(found)} products, {step_flops / 1e6:.2f} MFLOP a seed's step "
        f"(XLA counts {xla_flops / 1e6:.2f} with the elementwise work), {learner.n_lanes} lanes"
        f" ({learner.seed_axis}); roofline {statistics.median(roof):.1f} GFLOP/s, training"
        f" call {statistics.median(achieved):.1f} GFLOP/s"
    )
    for shape, count in sorted(shapes.items(), key=lambda kv: -kv[0].flops * kv[1]):
        dims = f"[{shape.m}, {shape.k}] x [{shape.k}, {shape.n}]"
        print(f"    {count:2d} x {dims}: fastest with {best_library[shape]}")
    return [
        Figure(f"seed_group_step_mflop_{label}", (step_flops / 1e6,), "MFLOP"),
        Figure(f"seed_group_roofline_gflops_{label}", tuple(roof), "GFLOP/s"),
        Figure(f"seed_group_train_gflops_{label}", tuple(achieved), "GFLOP/s"),
        Figure(f"seed_group_roofline_share_{label}", tuple(shares)),
    ]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
