"""Conformance suite: every optimiser behind the one interface passes the same checks.

Quality checks run each algorithm with its registry default (equal-budget) configuration on sphere and
Rastrigin; the interface checks use short runs. WCA / WCA-HS specifics follow at the end.
"""

from __future__ import annotations

import numpy as np
import pytest

from mission.optim._common import Run
from mission.optim.aco import abs_deviation_sums
from mission.optim.base import Bounds, FloatArray, initial_population, rastrigin, sphere
from mission.optim.hs import HS
from mission.optim.registry import (
    ALGORITHMS,
    default_budget_evaluations,
    default_iterations,
    make_optimizer,
)
from mission.optim.wca import WCA, stream_counts
from mission.optim.wcahs import WCAHS

SPHERE_BOUNDS = Bounds(np.full(10, -5.0), np.full(10, 5.0))
RASTRIGIN_BOUNDS = Bounds(np.full(5, -5.12), np.full(5, 5.12))
# Asymmetric box (one variable pinned, lower == upper) far from the optimum of Recorder's default
# objective, so the search presses on the bounds and clipping is exercised.
BOX = Bounds(np.array([-1.0, 0.0, 2.0, -3.0, 10.0, -0.5, 1.0]),
             np.array([1.0, 0.5, 4.0, 3.0, 12.0, 0.0, 1.0]))
SHORT = 20


class Recorder:
    """An objective that records every call, so tests can check batching, bounds and counts."""

    def __init__(self, fn=None):
        self.fn = fn or (lambda x: sphere(x - 20.0))  # optimum outside BOX: the search presses on its bounds
        self.calls: list[FloatArray] = []

    def __call__(self, x: FloatArray) -> FloatArray:
        self.calls.append(np.array(x, copy=True))
        return self.fn(x)

    @property
    def evaluations(self) -> int:
        return sum(len(c) for c in self.calls)

    @property
    def points(self) -> FloatArray:
        return np.concatenate(self.calls)


def short(name: str, iterations: int = SHORT, population: int = 20):
    return make_optimizer(name, population=population, iterations=iterations, hs_iterations=5)


# ---------------------------------------------------------------- quality, default budgets
@pytest.mark.parametrize("name", ALGORITHMS)
def test_sphere_reaches_1e_3(name):
    result = make_optimizer(name).minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(1))
    assert result.best_cost < 1e-3
    assert np.linalg.norm(result.best_x) < 0.05


@pytest.mark.parametrize("name", ALGORITHMS)
def test_rastrigin_well_below_random(name):
    random_mean = float(rastrigin(RASTRIGIN_BOUNDS.uniform(np.random.default_rng(0), 2000)).mean())  # ~93
    result = make_optimizer(name).minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(2))
    assert result.best_cost < 10.0 < random_mean / 5


def test_wca_hs_finds_rastrigin_global_minimum():
    # 20 seeds all reached 0 when this was written; any local minimum costs >= 0.99.
    for seed in (3, 4, 5):
        result = make_optimizer("wca-hs").minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(seed))
        assert result.best_cost < 0.5


def test_wca_near_rastrigin_global_minimum():
    # Plain WCA converges fast and often ends in a local minimum a few units of ~0.995 from the global one
    # (median 2.0, worst 7.0 over 20 seeds when written); that is what the HS phase of WCA-HS fixes.
    costs = [make_optimizer("wca").minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(s)).best_cost
             for s in range(5)]
    assert np.median(costs) < 3.0
    assert max(costs) < 10.0


# ---------------------------------------------------------------- interface conformance
@pytest.mark.parametrize("name", ALGORITHMS)
def test_same_seed_same_result_different_seed_different(name):
    opt = short(name)
    a = opt.minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(7))
    b = opt.minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(7))
    c = opt.minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(8))
    assert a.history == b.history and a.best_cost == b.best_cost
    np.testing.assert_array_equal(a.best_x, b.best_x)
    assert a.evaluations == b.evaluations
    assert a.history != c.history
    assert not np.array_equal(a.best_x, c.best_x)


@pytest.mark.parametrize("name", ALGORITHMS)
def test_points_in_bounds_batched_and_counted(name):
    f = Recorder()
    result = short(name).minimize(f, BOX, np.random.default_rng(3))
    pts = f.points
    assert np.all(pts >= BOX.lower) and np.all(pts <= BOX.upper)
    assert result.evaluations == f.evaluations == len(pts)
    # Whole batches: at most 3 objective calls per iteration (ABC: employed, onlooker, maybe a scout).
    assert len(f.calls) <= 3 * result.iterations + 1
    assert max(len(c) for c in f.calls) > 1
    assert result.evaluations <= default_budget_evaluations(name, 20, SHORT, 5) + SHORT
    np.testing.assert_allclose(result.best_cost, f.fn(result.best_x[None])[0])
    assert result.best_cost == pytest.approx(float(f.fn(pts).min()))


@pytest.mark.parametrize("name", ALGORITHMS)
def test_history_one_entry_per_iteration_and_non_increasing(name):
    opt = short(name)
    result = opt.minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(4))
    expected = SHORT + (5 if name == "wca-hs" else 0)
    assert len(result.history) == result.iterations == expected
    assert all(b <= a for a, b in zip(result.history, result.history[1:], strict=False))
    assert result.history[-1] == result.best_cost
    assert result.algorithm == name == opt.name


@pytest.mark.parametrize("name", ALGORITHMS)
def test_callback_once_per_iteration_and_early_stop(name):
    seen: list[tuple[int, float]] = []

    def callback(iteration: int, best: float) -> bool:
        seen.append((iteration, best))
        return iteration == 3

    f = Recorder(sphere)
    result = short(name).minimize(f, SPHERE_BOUNDS, np.random.default_rng(5), callback=callback)
    assert [i for i, _ in seen] == [0, 1, 2, 3]
    assert [b for _, b in seen] == result.history
    assert result.iterations == 4
    assert result.evaluations == f.evaluations


@pytest.mark.parametrize("name", ALGORITHMS)
def test_initial_rows_seed_the_population(name):
    f = Recorder(sphere)
    initial = np.zeros((1, 10))
    result = short(name).minimize(f, SPHERE_BOUNDS, np.random.default_rng(6), initial=initial)
    np.testing.assert_array_equal(f.calls[0][0], initial[0])
    assert result.history[0] == 0.0 and result.best_cost == 0.0
    with pytest.raises(ValueError):
        short(name).minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(6), initial=np.zeros((2, 3)))


@pytest.mark.parametrize("name", ALGORITHMS)
def test_constant_and_infinite_objectives_do_not_crash(name):
    for value in (3.0, np.inf):
        result = short(name, iterations=5).minimize(
            lambda x, v=value: np.full(len(x), v), SPHERE_BOUNDS, np.random.default_rng(0))
        assert result.best_cost == value and len(result.history) == result.iterations


# ---------------------------------------------------------------- registry
def test_registry_names_defaults_and_budgets():
    assert ALGORITHMS == ("wca-hs", "wca", "hs", "fa", "cs", "ga", "de", "aco", "abc")
    with pytest.raises(ValueError, match="wca-hs, wca, hs"):
        make_optimizer("pso")
    assert default_iterations("wca") == default_iterations("wca-hs") == 1000
    assert default_iterations("de") == default_iterations("hs") == 1100 and default_iterations("cs") == 550
    assert default_budget_evaluations("wca-hs") == 50 + 100 * 50 + 1000 * 49
    for name in ALGORITHMS:
        opt = make_optimizer(name)
        assert opt.name == name
        if name not in ("wca", "wca-hs"):
            # the baselines spend WCA-HS's nominal 50 x (100 + 1000) evaluations per iteration
            assert default_budget_evaluations(name) - (25 if name == "abc" else 50) == 55_000


@pytest.mark.parametrize("name", ALGORITHMS)
def test_budget_formula_matches_the_count(name):
    f = Recorder(sphere)
    result = make_optimizer(name, population=12, iterations=7, hs_iterations=3).minimize(
        f, SPHERE_BOUNDS, np.random.default_rng(9))
    planned = default_budget_evaluations(name, 12, 7, 3)
    assert planned <= result.evaluations <= planned + (7 if name == "abc" else 0)


# ---------------------------------------------------------------- WCA specifics
def test_stream_counts_hand_computed():
    # CN = [-4,-3,-2,-1,0], shares .4 .3 .2 .1 of 46 -> 18.4 13.8 9.2 4.6 -> 18 14 9 5.
    assert stream_counts(np.array([1.0, 2, 3, 4, 5]), 46).tolist() == [18, 14, 9, 5]
    # Four equal shares of 46 round (half away from zero) to 12 each: the weakest river gives up two.
    assert stream_counts(np.array([0.0, 0, 0, 0, 1]), 46).tolist() == [12, 12, 12, 10]
    # Rivers all as bad as the best stream get none at first; each is fed round(NS/6) from the sea.
    assert stream_counts(np.array([0.0, 100, 100, 100, 100.0001]), 46).tolist() == [27, 8, 6, 5]


def test_stream_counts_always_sum_with_none_zero():
    rng = np.random.default_rng(0)
    for _ in range(500):
        nsr = int(rng.integers(1, 9))
        n_stream = int(rng.integers(nsr, 60))
        kind = rng.integers(4)
        costs = np.sort(rng.standard_normal(nsr + 1) * 10.0 ** rng.integers(-3, 6))
        if kind == 1:
            costs = np.round(costs)  # ties
        elif kind == 2:
            costs[:] = 1.0  # constant objective
        elif kind == 3:
            costs[rng.integers(1, nsr + 1):] = np.inf  # infeasible / non-finite
        ns = stream_counts(costs, n_stream)
        assert ns.shape == (nsr,) and ns.sum() == n_stream and ns.min() >= 1
        assert np.all(np.diff(ns) <= 0)


def test_wca_sea_is_always_the_best_evaluated():
    checks = []

    def observer(pop: FloatArray, cost: FloatArray) -> None:
        checks.append((cost[0] == cost.min(), cost[0] == run.f.best_cost,
                       np.isclose(rastrigin(pop[:1])[0], cost[0])))

    wca = WCA(iterations=200)
    run = Run(rastrigin, RASTRIGIN_BOUNDS, None)
    rng = np.random.default_rng(11)
    pop = initial_population(RASTRIGIN_BOUNDS, rng, wca.population)
    extra = wca.search(run, rng, pop, run.f(pop), observer=observer)
    assert len(checks) == 200 and all(all(c) for c in checks)
    assert extra["sea_cost"] == run.f.best_cost
    assert extra["wca_rained_streams"] > 0  # rivers rain their streams (rand < 0.1) along the way


def test_wca_two_calls_and_npop_minus_one_evaluations_per_iteration():
    f = Recorder(sphere)
    result = WCA(iterations=30).minimize(f, SPHERE_BOUNDS, np.random.default_rng(0))
    assert [len(c) for c in f.calls] == [50] + [46, 3] * 30
    assert result.evaluations == 50 + 30 * 49
    assert result.extra["wca_stream_counts"] == sorted(result.extra["wca_stream_counts"], reverse=True)


def test_wca_streams_move_to_the_sea_with_a_scalar_rand_and_to_rivers_with_a_vector():
    # Stream -> sea: X' = X + t (sea - X) with one t in [0, 2]; stream -> river: t differs per variable.
    wide = Bounds(np.full(4, -100.0), np.full(4, 100.0))
    f = Recorder(sphere)
    rng = np.random.default_rng(1)
    start = initial_population(wide, rng, 12) * 0.2  # well inside: no clipping in one step
    WCA(population=12, n_sr=2, iterations=1).minimize(f, wide, rng, initial=start)
    first, moved = f.calls[0], f.calls[1]
    ordered = first[np.argsort(sphere(first), kind="stable")]
    sea, river, old = ordered[0], ordered[1], ordered[2:]
    n_sea = int(stream_counts(sphere(ordered[:3]), 10)[0])
    t_sea = (moved[:n_sea] - old[:n_sea]) / (sea - old[:n_sea])
    assert np.allclose(t_sea, t_sea[:, :1]) and np.all((t_sea >= 0) & (t_sea <= 2))
    t_river = (moved[n_sea:] - old[n_sea:]) / (river - old[n_sea:])
    assert np.all((t_river >= 0) & (t_river <= 2)) and np.all(np.ptp(t_river, axis=1) > 1e-6)


def test_wca_rejects_too_small_population():
    with pytest.raises(ValueError):
        WCA(population=6, n_sr=4)


# ---------------------------------------------------------------- WCA-HS specifics
def test_wca_hs_is_hs_then_wca_from_the_final_harmony_memory():
    hybrid = WCAHS(population=20, hs_iterations=15, iterations=25)
    result = hybrid.minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(12))
    # The same composition by hand, from the same seed.
    rng = np.random.default_rng(12)
    run = Run(rastrigin, RASTRIGIN_BOUNDS, None)
    memory = initial_population(RASTRIGIN_BOUNDS, rng, 20)
    memory, cost = HS(population=20, iterations=15).search(run, rng, memory, run.f(memory))
    WCA(population=20, iterations=25).search(run, rng, memory, cost)
    assert result.history == run.history and len(result.history) == 40
    assert result.evaluations == run.f.evaluations == 20 + 15 * 20 + 25 * 19
    assert result.extra["hs_iterations"] == 15 and result.extra["wca_iterations"] == 25
    assert result.extra["hs_evaluations"] == 20 + 15 * 20


def test_wca_hs_stop_during_hs_skips_wca():
    result = WCAHS(population=20, hs_iterations=15, iterations=25).minimize(
        sphere, SPHERE_BOUNDS, np.random.default_rng(0), callback=lambda i, _: i == 9)
    assert result.iterations == 10 and result.extra["wca_iterations"] == 0
    assert result.evaluations == 20 + 10 * 20


def test_hs_geem_reading_one_harmony_per_iteration():
    f = Recorder(sphere)
    result = HS(population=10, iterations=50, batch=1).minimize(f, SPHERE_BOUNDS, np.random.default_rng(0))
    assert [len(c) for c in f.calls] == [10] + [1] * 50 and result.evaluations == 60


def test_aco_sigma_sums_match_brute_force():
    rng = np.random.default_rng(0)
    for k, dim in ((2, 1), (7, 3), (50, 15)):
        archive = rng.standard_normal((k, dim)) * 5 + 100.0
        archive[1] = archive[0]  # ties
        brute = np.abs(archive[None, :, :] - archive[:, None, :]).sum(axis=1)
        np.testing.assert_allclose(abs_deviation_sums(archive), brute, rtol=1e-9, atol=1e-9)


def test_wca_hs_without_hs_phase_is_plain_wca():
    hybrid = WCAHS(population=20, hs_iterations=0, iterations=30).minimize(
        rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(13))
    plain = WCA(population=20, iterations=30).minimize(rastrigin, RASTRIGIN_BOUNDS, np.random.default_rng(13))
    assert hybrid.history == plain.history and hybrid.evaluations == plain.evaluations


# ---------------------------------------------------------------- bounded evaluation
class BoundedSphere:
    """A sphere that gives up (inf) on every row above its limit, and counts how often it did."""

    def __init__(self):
        self.given_up = 0

    def __call__(self, x):
        return sphere(x)

    def bounded(self, x, limit):
        cost = sphere(x)
        above = cost > limit
        self.given_up += int(above.sum())
        return np.where(above, np.inf, cost)


@pytest.mark.parametrize("name", ["wca-hs", "wca", "hs", "de"])
def test_bounded_evaluation_takes_the_same_path_as_full_evaluation(name):
    # WCA's streams, HS's new harmonies and DE's trials are only compared with one known cost; giving up on
    # the rows above it must not change a single decision.
    bounded = BoundedSphere()
    fast = make_optimizer(name, iterations=60).minimize(bounded, SPHERE_BOUNDS, np.random.default_rng(4))
    full = make_optimizer(name, iterations=60).minimize(sphere, SPHERE_BOUNDS, np.random.default_rng(4))
    assert bounded.given_up > 0
    np.testing.assert_array_equal(fast.best_x, full.best_x)
    assert fast.history == full.history and fast.evaluations == full.evaluations


def test_counting_objective_falls_back_to_full_evaluation_and_never_records_an_abandoned_row():
    plain = Run(sphere, SPHERE_BOUNDS, None).f
    x = SPHERE_BOUNDS.uniform(np.random.default_rng(0), 8)
    np.testing.assert_array_equal(plain.bounded(x, np.zeros(8)), sphere(x))
    assert plain.evaluations == 8
    objective = BoundedSphere()
    counting = Run(objective, SPHERE_BOUNDS, None).f
    cost = counting.bounded(x, np.full(8, np.median(sphere(x))))
    assert objective.given_up == int(np.isinf(cost).sum()) == 4 and counting.evaluations == 8
    assert counting.best_cost == sphere(x).min()
