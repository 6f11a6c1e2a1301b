"""The staged choice of effects: which catalogue effects, in which order, the data support.

Selection rule (guard against over-selection)
---------------------------------------------
Stage by stage, each remaining effect is fitted on top of the effects already
chosen and then jointly with them; within a stage the candidates are taken in
order of increasing ``k`` and the best of each group replaces the current choice
(start: nothing more) only if its BIC is lower by more than ``BIC_MARGIN`` = 10.
Ten is the "very strong evidence" grade of Kass & Raftery (1995), a Bayes factor
of about 150; for a one-parameter effect on pure noise it needs a chi-square(1)
gain above 10 + ln(n) (about 15 at n = 150, p ~ 1e-4). After at most
``MAX_STAGES`` stages, every chosen effect must still beat its absence by the
margin (the others refitted), and an effect is swapped for another where that
lowers the BIC (more parameters must pay the margin): the first stage's pick is
the effect that best mimics the whole residual, which need not be one of its
parts. When the stages end with fewer than two effects, every pair is fitted
jointly and replaces them if it beats them by the margin (two effects that cancel
in part, an offset and a drift of opposite signs, are each too weak alone). Of
two effects the order that fits better is kept (they do not commute). Effects
fitting about as well as stage 1's choice are listed in ``selection.ambiguous_with``.
"""
import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import optimize

from analysis.residual.effects import EFFECTS, compose, fit_data, fit_effect
from analysis.residual.noise import bic_ar1
from analysis.residual.records import at_precision

# Required BIC improvement for a candidate with more parameters (see docstring).
BIC_MARGIN = 10.0
# Noise-model / fit alternations per candidate (the fit is weighted by phi, phi is re-estimated), stopped
# once phi moves by less than PHI_TOLERANCE.
AR_ITERATIONS = 3
PHI_TOLERANCE = 5e-3
# Most effects a diagnosis chains (stages).
MAX_STAGES = 2


def select(candidates, margin=None):
    """Choose an effect: by increasing k, the best of each group replaces the
    current choice only if it lowers the BIC by more than ``margin``
    (default ``BIC_MARGIN``)."""
    margin = BIC_MARGIN if margin is None else margin
    chosen = "none"
    for k in sorted({c["k"] for c in candidates.values()} - {0}):
        group = [name for name, c in candidates.items() if c["k"] == k]
        best = min(group, key=lambda name: candidates[name]["bic"])
        if candidates[best]["bic"] < candidates[chosen]["bic"] - margin:
            chosen = best
    return chosen


def rivals(candidates, chosen, margin=None):
    """Other effects that also beat ``none`` by ``margin`` and whose BIC is within
    ``margin`` (default ``BIC_MARGIN``) of the chosen one: the data do not
    clearly tell them apart."""
    margin = BIC_MARGIN if margin is None else margin
    if chosen == "none":
        return []
    none_bic, chosen_bic = candidates["none"]["bic"], candidates[chosen]["bic"]
    return [name for name, c in candidates.items()
            if name not in ("none", chosen)
            and c["bic"] < none_bic - margin and c["bic"] < chosen_bic + margin]


def _n_parameters(stack):
    return int(sum(len(effect.parameters) for effect, _ in stack))


@dataclass(frozen=True)
class _Points:
    """The points a selection works on: sorted ``x``, measured ``m``, the simulated ``curve``, the
    reference ``x0``, the y magnitude ``scale`` and the noise profile's ``weight`` (1 / relative SD)."""

    x: np.ndarray
    m: np.ndarray
    curve: Callable
    x0: float
    scale: float
    weight: np.ndarray


def _refine(p, stack, phi):
    """Joint least squares of every parameter of ``stack``, weighted by the noise model (``phi``, weight).

    Effects fitted one after another are not each other's best fit (a gain fitted first takes
    part of a drift); the joint refinement from the stage-wise values removes that bias.
    """
    if _n_parameters(stack) == 0:
        return stack
    d = fit_data(p.x, p.m, p.curve, phi, p.x0, p.weight)
    sizes = [len(e.parameters) for e, _ in stack]
    lo, hi = [], []
    for effect, _ in stack:
        b = effect.bounds(d) if effect.bounds else (np.full(len(effect.parameters), -np.inf),
                                                   np.full(len(effect.parameters), np.inf))
        lo.append(np.asarray(b[0], float))
        hi.append(np.asarray(b[1], float))
    lo, hi = np.concatenate(lo), np.concatenate(hi)
    theta0 = np.concatenate([np.asarray(t, float) for _, t in stack])
    inner = np.where(np.isfinite(hi - lo), 1e-9 * (hi - lo), 0.0)
    theta0 = np.clip(theta0, lo + inner, hi - inner)
    cuts = np.cumsum(sizes)[:-1]

    def split(theta):
        return [(effect, part) for (effect, _), part in zip(stack, np.split(theta, cuts))]

    def resid(theta):
        return d.w(p.m - compose(p.curve, split(theta), p.x0)(p.x))

    cost0 = float(np.sum(resid(theta0) ** 2))
    res = optimize.least_squares(resid, theta0, bounds=(lo, hi), x_scale="jac")
    return split(res.x) if 2 * res.cost <= cost0 else split(theta0)


def _score(p, stack):
    """Prediction, residual, AR(1) BIC (of the weighted residual), phi and RSS of a fitted stack."""
    pred = compose(p.curve, stack, p.x0)(p.x)
    e = p.m - pred
    value, phi, _ = bic_ar1(e * p.weight, _n_parameters(stack), p.scale)
    return {"stack": stack, "prediction": pred, "e": e, "bic": value, "phi": phi,
            "rss": float(np.dot(e, e)), "rmse": float(np.sqrt(np.mean(e * e)))}


def _alternate(fit_at, phi):
    """Alternate a fit with its noise model: ``fit_at(phi)`` fits weighted by phi (GLS) and returns a dict
    whose ``phi`` is re-estimated from what is left; at most ``AR_ITERATIONS`` passes, until phi moves by
    less than ``PHI_TOLERANCE``. Returns the last fit."""
    fit = None
    for _ in range(AR_ITERATIONS):
        fit = fit_at(phi)
        converged = abs(fit["phi"] - phi) < PHI_TOLERANCE
        phi = fit["phi"]
        if converged:
            break
    return fit


def _fit_on_top(p, base_stack, effect, phi):
    """Fit ``effect`` on top of ``base_stack`` (then jointly with it), alternating with the noise model."""
    def fit_at(phi):
        d = fit_data(p.x, p.m, compose(p.curve, base_stack, p.x0), phi, p.x0, p.weight)
        stack = list(base_stack) + [(effect, fit_effect(effect, d))]
        return _score(p, _refine(p, stack, phi) if base_stack else stack)

    return _alternate(fit_at, phi)


def _refit(p, stack, phi):
    """A stack refitted jointly (e.g. with one effect taken out), alternating with the noise model; each
    pass starts from the last one's parameters."""
    def fit_at(phi):
        nonlocal stack
        fit = _score(p, _refine(p, stack, phi))
        stack = fit["stack"]
        return fit

    return _alternate(fit_at, phi)


def _candidate_record(effect, fit):
    theta = fit["stack"][-1][1]
    return {"parameters": dict(zip(effect.parameters, map(float, theta))), "model": effect.description,
            "parameter_units": dict(zip(effect.parameters, effect.units)), "k": len(effect.parameters),
            "rss": fit["rss"], "bic": fit["bic"], "rmse": fit["rmse"], "noise_lag1_autocorrelation": fit["phi"]}


def _select_stages(p, max_stages):
    """The staged selection on one set of points (see the module docstring): forward stages, the pairs
    when the stages end with fewer than two effects, then backward (every effect must beat its absence
    by the margin), swaps (an effect replaced by another where that lowers the BIC: the first stage's
    pick need not be the right one once a second effect is in) and the better order of two."""
    base = _score(p, [])
    none_record = {"parameters": {}, "model": EFFECTS["none"].description, "parameter_units": {}, "k": 0,
                   "rss": base["rss"], "bic": base["bic"], "rmse": base["rmse"],
                   "noise_lag1_autocorrelation": base["phi"]}
    rounding = at_precision(base["rmse"], p.m)
    stages, candidates, ambiguous = [], {"none": none_record}, []
    fits, first_fits = {}, {}
    chosen = base
    while not rounding and len(stages) < max_stages:
        taken = {effect.name for effect, _ in chosen["stack"]}
        stage_candidates = {"none": {"k": 0, "bic": chosen["bic"]}}
        fits = {}
        for name, effect in EFFECTS.items():
            if name == "none" or name in taken:
                continue
            fit = _fit_on_top(p, chosen["stack"], effect, chosen["phi"])
            fits[name] = fit
            stage_candidates[name] = {"k": len(effect.parameters), "bic": fit["bic"]}
            if not stages:
                record = _candidate_record(effect, fit)
                if name == "delay":
                    record["n_outside_simulated"] = int(np.sum(p.curve.outside(p.x - fit["stack"][-1][1][0])))
                candidates[name] = record
        pick = select(stage_candidates)
        stages.append({"stage": len(stages) + 1, "effect": pick,
                       "delta_bic": {name: float(chosen["bic"] - c["bic"]) for name, c in stage_candidates.items()
                                     if name != "none"}})
        if len(stages) == 1:
            ambiguous = rivals(candidates, pick)
        if not stages[1:]:
            first_fits = fits
        if pick == "none":
            break
        chosen = fits[pick]
    if not rounding and max_stages >= 2 and len(chosen["stack"]) < 2:
        # two effects that cancel in part (an offset and a drift of opposite signs) are each too weak alone, and
        # the effect that best mimics two may leave a second that no longer passes: the pairs, fitted jointly,
        # replace what the stages found if they beat it by the margin
        pairs = {}
        for first, second in itertools.combinations(first_fits, 2):
            pairs[f"{first}+{second}"] = _fit_on_top(p, first_fits[first]["stack"], EFFECTS[second],
                                                     first_fits[first]["phi"])
        best = min(pairs, key=lambda name: pairs[name]["bic"])
        gain = chosen["bic"] - pairs[best]["bic"]
        stages.append({"stage": "pairs", "effect": best if gain > BIC_MARGIN else "none",
                       "delta_bic": {name: float(chosen["bic"] - fit["bic"]) for name, fit in pairs.items()}})
        if gain > BIC_MARGIN:
            chosen = pairs[best]
    # Backward: every effect kept must still beat its absence by the margin, the others refitted jointly
    removed = []
    while len(chosen["stack"]) >= 2:
        trials = []
        for i in range(len(chosen["stack"])):
            reduced = _refit(p, chosen["stack"][:i] + chosen["stack"][i + 1:], chosen["phi"])
            trials.append((reduced["bic"], i, reduced))
        best_bic, i, reduced = min(trials, key=lambda t: t[0])
        if chosen["bic"] < best_bic - BIC_MARGIN:
            break
        removed.append(chosen["stack"][i][0].name)
        chosen = reduced
    swapped = []
    for _ in range(2 * MAX_STAGES):
        if not chosen["stack"]:
            break
        taken = {effect.name for effect, _ in chosen["stack"]}
        best = None
        for i in range(len(chosen["stack"])):
            others = chosen["stack"][:i] + chosen["stack"][i + 1:]
            for name, effect in EFFECTS.items():
                if name == "none" or name in taken:
                    continue
                trial = _fit_on_top(p, others, effect, chosen["phi"])
                # the selection rule: more parameters must pay the margin, fewer or as many only do better
                gain = chosen["bic"] - trial["bic"]
                need = BIC_MARGIN if len(effect.parameters) > len(chosen["stack"][i][0].parameters) else 0.0
                if gain > need and (best is None or trial["bic"] < best[0]["bic"]):
                    best = (trial, chosen["stack"][i][0].name, name)
        if best is None:
            break
        swapped.append({"out": best[1], "in": best[2], "delta_bic": float(chosen["bic"] - best[0]["bic"])})
        chosen = best[0]
    if len(chosen["stack"]) >= 2:  # effects do not commute ((s + c) e^(-zeta x) is not s e^(-zeta x) + c): the
        # order that fits better
        for order in itertools.permutations(chosen["stack"]):
            if list(order) == chosen["stack"]:
                continue
            trial = _refit(p, list(order), chosen["phi"])
            if trial["bic"] < chosen["bic"]:
                chosen = trial
    return base, chosen, stages, candidates, ambiguous, removed, swapped, rounding
