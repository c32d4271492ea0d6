"""How a supersampled pixel's s x s rays make its per-pixel values.

    rgb            the mean of the samples' colours
    status, exit   of the pixel's representative sample: the sample nearest the pixel
                   centre among those with the most frequent status (a tie between
                   statuses goes to the one whose sample is nearer the centre)
    evaluations    summed over the samples (the pixel's cost)
    energy_error   the largest of the samples'
    scene maps     by the map's rule (a scene's ``info["map_rules"]``; default "mean_hit"):
      "mean"       the mean over all samples, a sample without a value (NaN, e.g. a ray
                   that missed the disk) counting 0: the intensity, i.e. the pixel's mean
                   specific intensity; NaN only if no sample has a value
      "mean_hit"   the mean over the samples that have a value (redshift, hit radius);
                   NaN if none has
      "majority"   the most frequent value among the samples that have one, a tie going
                   to the value of the sample nearest the centre (image order, crossings)

With supersample = 1 every rule gives the ray's own value. The rules are in the
image's provenance ("supersample_rules") and so in the FITS and .npz headers.
"""

from __future__ import annotations

import numpy as np

from symgen.errors import InputError

RULES = {
    "mean": "mean over the pixel's samples, samples without a value counting 0 (NaN if none has one)",
    "mean_hit": "mean over the pixel's samples that have a value (NaN if none has one)",
    "majority": "most frequent value among the samples that have one; a tie goes to the sample nearest the centre",
}
DEFAULT_RULE = "mean_hit"
FIXED = {
    "rgb": "mean of the samples' colours",
    "status": "of the representative sample: nearest the centre among those with the most frequent status",
    "exit": "of the representative sample",
    "evaluations": "sum over the samples",
    "energy_error": "largest over the samples",
}


def centre_rank(supersample: int) -> np.ndarray:
    """(s*s,) rank of each sample (row-major in the pixel) by its distance from the
    pixel centre: 0 the nearest; equal distances ranked by sample index."""
    s = supersample
    off = (np.arange(s) + 0.5) / s - 0.5
    d2 = (off[:, None] ** 2 + off[None, :] ** 2).ravel()
    order = np.lexsort((np.arange(s * s), np.round(d2, 12)))
    rank = np.empty(s * s, dtype=np.int64)
    rank[order] = np.arange(s * s)
    return rank


def _winner(codes: np.ndarray, valid: np.ndarray, rank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel (row of codes, (P, m) ints): (the most frequent valid code, ties to the
    code whose sample is nearest the centre; the index of that sample). Pixels with no
    valid sample get sample -1."""
    p, m = codes.shape
    best_score = np.full(p, -1, dtype=np.int64)
    best_sample = np.full(p, -1, dtype=np.int64)
    win = np.zeros(p, dtype=codes.dtype)
    for k in np.unique(codes[valid]):
        mask = valid & (codes == k)
        count = mask.sum(axis=1)
        near = np.where(mask, rank[None, :], m).min(axis=1)  # rank of its sample nearest the centre
        score = np.where(count > 0, count * (m + 1) + (m - near), -1)
        better = score > best_score
        best_score = np.where(better, score, best_score)
        win = np.where(better, k, win)
        sample = np.where(mask & (rank[None, :] == near[:, None]), np.arange(m)[None, :], m).min(axis=1)
        best_sample = np.where(better, sample, best_sample)
    return win, best_sample


def representative(status: np.ndarray, supersample: int) -> np.ndarray:
    """(P,) index, in each pixel's samples, of its representative sample (status (P, m))."""
    _, codes = np.unique(status, return_inverse=True)
    codes = codes.reshape(status.shape)
    _, sample = _winner(codes, np.ones(codes.shape, dtype=bool), centre_rank(supersample))
    return sample


def reduce_map(values: np.ndarray, rule: str, supersample: int) -> np.ndarray:
    """(P,) pixel values from per-sample values (P, m) by `rule` (see RULES)."""
    v = np.asarray(values, dtype=np.float64)
    has = np.isfinite(v)
    n = has.sum(axis=1)
    total = np.where(has, v, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        if rule == "mean":
            return np.where(n > 0, total / v.shape[1], np.nan)
        if rule == "mean_hit":
            return np.where(n > 0, total / n, np.nan)
    if rule == "majority":
        win, sample = _winner(np.where(has, v, 0.0), has, centre_rank(supersample))
        return np.where(sample >= 0, win, np.nan)
    raise InputError(f"unknown map rule {rule!r}; available: {', '.join(RULES)}")


def rules(scene) -> dict[str, str]:
    """{map name: rule} the scene declares (maps not named take DEFAULT_RULE)."""
    declared = dict(scene.info.get("map_rules", {}))
    for name, rule in declared.items():
        if rule not in RULES:
            raise InputError(f"scene map {name!r}: unknown rule {rule!r}; available: {', '.join(RULES)}")
    return declared


def described(scene) -> dict[str, str]:
    """{value: how a supersampled pixel gets it}, for the provenance."""
    out = dict(FIXED)
    out.update({name: RULES[rule] for name, rule in rules(scene).items()})
    out["other maps"] = RULES[DEFAULT_RULE]
    return out
