"""Aggregate statistics of runs across seeds, as Agarwal et al. (2021, "Deep RL at the edge of
the statistical precipice") recommend and their rliable library computes them.

Import it (scripts/ on sys.path):

    import stats
    point, (low, high) = stats.iqm_ci({"waypoints": [2.1, 3.0, 2.7, 3.3]})
    p, (low, high) = stats.probability_of_improvement({"waypoints": x}, {"waypoints": y})
    fractions, low, high = stats.performance_profile({"waypoints": x}, taus)

Scores come as strata: a dict task -> the runs' scores on that task (one number per run, e.g.
each seed's mean_targets at 500k steps). A confidence interval comes from the stratified
bootstrap: each resample draws, within every task separately, as many runs as the task has,
with replacement (scipy.stats.bootstrap with one sample per task, paired=False), and the
interval is the percentile interval of the statistic over the resamples (2.5th and 97.5th
percentiles for 95%). Probability of improvement resamples the two methods' runs
independently of each other.

Resamples: DEFAULT_REPS = 10000, seeded with DEFAULT_SEED, so a table is the same every time it
is made. rliable uses 2000 for curves and 50000 for its headline figures. At 10000 the count of
resamples below the 2.5th percentile (250) varies by about +-16 from one seed to another, which
moves the endpoint by about 0.03 of the bootstrap distribution's standard deviation (for a
normal-shaped one): far below the second decimal of the tables here, while a table of 10
methods x 2 steps takes seconds. summarize_results.py draws its curves with 2000 per point.

A stratum with fewer than two runs cannot be resampled into anything but itself: the interval
is then None (the caller shows it as missing), never a made-up width.
"""
import numpy as np
from scipy import stats

DEFAULT_REPS = 10000
DEFAULT_SEED = 0
DEFAULT_CONFIDENCE = 0.95


def iqm(scores, axis=None):
    """The interquartile mean: the mean after cutting int(n/4) runs from each end (rliable's
    25% trimmed mean, scipy.stats.trim_mean(x, 0.25)). [1..8] -> mean(3, 4, 5, 6) = 4.5."""
    return stats.trim_mean(np.asarray(scores, dtype=float), 0.25, axis=axis)


def as_strata(scores):
    """A dict task -> scores (or a bare list, one task) as a list of float arrays, in the
    dict's task order. An empty stratum or a non-finite score is refused with a ValueError."""
    groups = scores if isinstance(scores, dict) else {"": scores}
    strata = []
    for task, values in groups.items():
        values = np.asarray(values, dtype=float).ravel()
        if values.size == 0:
            raise ValueError(f"no scores for task '{task}'")
        if not np.all(np.isfinite(values)):
            raise ValueError(f"task '{task}': scores must be finite numbers, got {values.tolist()}")
        strata.append(values)
    if not strata:
        raise ValueError("no scores")
    return strata


def bootstrap_ci(samples, statistic, reps=DEFAULT_REPS, seed=DEFAULT_SEED,
                 confidence=DEFAULT_CONFIDENCE):
    """Percentile interval (low, high) of statistic(*samples, axis=-1) over reps bootstrap
    resamples, each sample resampled on its own (stratified); None if a sample has fewer than
    two values. The statistic may return a vector: low and high are then arrays."""
    if min(len(s) for s in samples) < 2:
        return None
    result = stats.bootstrap(tuple(samples), statistic, n_resamples=reps, batch=1000,
                             paired=False, vectorized=True, confidence_level=confidence,
                             method="percentile", random_state=np.random.default_rng(seed))
    return result.confidence_interval.low, result.confidence_interval.high


def _pooled_iqm(*strata, axis=-1):
    """IQM of all tasks' runs together (rliable's aggregate: trim_mean over runs x tasks)."""
    return iqm(np.concatenate(strata, axis=axis), axis=axis)


def iqm_ci(scores, reps=DEFAULT_REPS, seed=DEFAULT_SEED, confidence=DEFAULT_CONFIDENCE):
    """(IQM over all runs of all tasks, its stratified bootstrap interval (low, high) or None)."""
    strata = as_strata(scores)
    point = float(_pooled_iqm(*strata))
    ci = bootstrap_ci(strata, _pooled_iqm, reps, seed, confidence)
    return point, None if ci is None else (float(ci[0]), float(ci[1]))


def _improvement(x, y, axis=-1):
    """P(X > Y) + P(X = Y) / 2 of one task along axis: the Mann-Whitney U statistic of x,
    U = #{(i, j): x_i > y_j} + #{(i, j): x_i = y_j} / 2, over the n x m pairs."""
    x = np.moveaxis(x, axis, -1)[..., :, None]
    y = np.moveaxis(y, axis, -1)[..., None, :]
    return (x > y).mean(axis=(-2, -1)) + 0.5 * (x == y).mean(axis=(-2, -1))


def probability_of_improvement(x_scores, y_scores, reps=DEFAULT_REPS, seed=DEFAULT_SEED,
                               confidence=DEFAULT_CONFIDENCE):
    """(P(X > Y), its bootstrap interval or None): the chance that a run of method X scores above
    a run of method Y on the same task, ties counting one half, averaged over the tasks both
    have (rliable's probability_of_improvement). The runs of X and of Y are resampled
    independently, within each task. A task only one of them has is refused (ValueError): a
    comparison needs both on it."""
    x_groups = x_scores if isinstance(x_scores, dict) else {"": x_scores}
    y_groups = y_scores if isinstance(y_scores, dict) else {"": y_scores}
    if set(x_groups) != set(y_groups):
        raise ValueError(f"X and Y must have the same tasks, got {sorted(x_groups)} and "
                         f"{sorted(y_groups)}")
    tasks = list(x_groups)
    xs = as_strata({t: x_groups[t] for t in tasks})
    ys = as_strata({t: y_groups[t] for t in tasks})

    def statistic(*samples, axis=-1):
        k = len(samples) // 2
        return np.mean([_improvement(samples[i], samples[k + i], axis) for i in range(k)], axis=0)

    point = float(statistic(*xs, *ys))
    ci = bootstrap_ci(xs + ys, statistic, reps, seed, confidence)
    return point, None if ci is None else (float(ci[0]), float(ci[1]))


def _profile(taus):
    """The statistic of a performance profile at taus: per task the fraction of runs scoring
    above each tau, averaged over the tasks (each task weighs the same); taus on the first axis."""
    taus = np.asarray(taus, dtype=float)

    def statistic(*strata, axis=-1):
        per_task = []
        for s in strata:
            s = np.moveaxis(s, axis, -1)[..., None, :]  # (..., 1, runs)
            per_task.append((s > taus[:, None]).mean(axis=-1))  # (..., taus)
        return np.moveaxis(np.mean(per_task, axis=0), -1, 0)  # (taus, ...)
    return statistic


def performance_profile(scores, taus, reps=DEFAULT_REPS, seed=DEFAULT_SEED,
                        confidence=DEFAULT_CONFIDENCE):
    """(fractions, low, high): for each tau the fraction of runs with a score above tau (a
    task's fraction, averaged over tasks), and its stratified bootstrap band (low and high
    None when a task has fewer than two runs). [1, 2, 3, 4] at tau 2 -> 0.5 (3 and 4)."""
    strata = as_strata(scores)
    statistic = _profile(taus)
    fractions = statistic(*strata)
    ci = bootstrap_ci(strata, statistic, reps, seed, confidence)
    if ci is None:
        return fractions, None, None
    return fractions, np.asarray(ci[0]), np.asarray(ci[1])


def tau_grid(values, points=101):
    """An evenly spaced grid of thresholds from the lowest score to the highest (both
    included), for performance profiles; a single point when all scores are equal."""
    values = np.asarray(values, dtype=float)
    low, high = float(values.min()), float(values.max())
    return np.array([low]) if low == high else np.linspace(low, high, points)
