"""The optimisers by name, with the seed's default budgets.

WCA and WCA-HS default to the seed's 1000 WCA iterations (WCA-HS: after 100 HS iterations), population 50.
A baseline's default iteration count spends the same nominal budget as WCA-HS,
``population * (hs_iterations + 1000)`` = 50 x 1100 = 55,000 evaluations, divided by what one of its
iterations evaluates:

=========  ==========================  ==================  ====================================
algorithm  evaluations per iteration   default iterations  total evaluations (population 50)
=========  ==========================  ==================  ====================================
wca-hs     HS: P, then WCA: P - 1      100 HS + 1000 WCA   50 + 100 x 50 + 1000 x 49 = 54,050
wca        P - 1                       1000                50 + 1000 x 49 = 49,050
hs         P (a batch of HMS)          1100                50 + 1100 x 50 = 55,050
fa         P (Yang's code)             1100                55,050
cs         2 P                         550                 55,050
ga, de     P                           1100                55,050
aco        P ants                      1100                55,050
abc        P (P/2 employed + onlooker) 1100                25 + 1100 x 50 + scouts (<= 1 a cycle)
=========  ==========================  ==================  ====================================

Every run also evaluates its initial population once (counted in ``OptimResult.evaluations``).
"""

from __future__ import annotations

from ._common import check_positive
from .abc_ import ABC
from .aco import ACOR
from .base import Optimizer
from .cs import CS
from .de import DE
from .fa import FA
from .ga import GA
from .hs import HS
from .names import ALGORITHMS
from .wca import WCA
from .wcahs import WCAHS

SEED_WCA_ITERATIONS = 1000
SEED_HS_ITERATIONS = 100
SEED_POPULATION = 50
# every optimiser but the two-phase WCA-HS, by name: constructed from population and iterations alone
_SINGLE_PHASE: dict[str, type] = {"wca": WCA, "hs": HS, "fa": FA, "cs": CS, "ga": GA, "de": DE, "aco": ACOR,
                                  "abc": ABC}


def _check_name(name: str) -> str:
    key = name.strip().lower()
    if key not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}")
    return key


def evaluations_per_iteration(name: str, population: int) -> int:
    """Objective evaluations one iteration of ``name`` makes (WCA-HS: those of a WCA iteration)."""
    key = _check_name(name)
    if key in ("wca", "wca-hs"):
        return population - 1
    if key == "cs":
        return 2 * population
    if key == "abc":
        return 2 * (population // 2)
    return population


def default_iterations(name: str, population: int = SEED_POPULATION,
                       hs_iterations: int = SEED_HS_ITERATIONS) -> int:
    """The seed's iterations for WCA / WCA-HS (1000); for the others the equal-budget count."""
    key = _check_name(name)
    if key in ("wca", "wca-hs"):
        return SEED_WCA_ITERATIONS
    budget = population * (hs_iterations + SEED_WCA_ITERATIONS)
    return max(1, round(budget / evaluations_per_iteration(key, population)))


def make_optimizer(name: str, *, population: int = SEED_POPULATION, iterations: int | None = None,
                   hs_iterations: int = SEED_HS_ITERATIONS) -> Optimizer:
    """The optimiser called ``name`` (one of :data:`ALGORITHMS`), its other parameters at their defaults.

    ``iterations=None`` takes :func:`default_iterations`; ``hs_iterations`` is WCA-HS's HS phase (and,
    for the baselines, part of the equal budget). Raises ValueError for unknown names or bad sizes.
    """
    key = _check_name(name)
    check_positive(population=population)
    iters = default_iterations(key, population, hs_iterations) if iterations is None else iterations
    check_positive(iterations=iters)
    if key == "wca-hs":
        return WCAHS(population=population, iterations=iters, hs_iterations=hs_iterations)
    return _SINGLE_PHASE[key](population=population, iterations=iters)


def default_budget_evaluations(name: str, population: int = SEED_POPULATION, iterations: int | None = None,
                               hs_iterations: int = SEED_HS_ITERATIONS) -> int:
    """Evaluations a full run of ``make_optimizer(name, ...)`` makes, initial population included.

    Exact for all but ABC, whose scouts add at most one evaluation per cycle beyond this figure.
    """
    key = _check_name(name)
    iters = default_iterations(key, population, hs_iterations) if iterations is None else iterations
    per = evaluations_per_iteration(key, population)
    if key == "wca-hs":
        return population + hs_iterations * population + iters * per
    if key == "abc":
        return population // 2 + iters * per
    return population + iters * per
