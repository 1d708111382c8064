"""The headline statistics of a Monte Carlo comparison, recomputed from its independent passes.

A comparison of a test image against a path-traced reference has K passes: per-pass reference means
r_k of n_k samples (N = sum n_k) and, where the test side is path traced too, per-pass test means t_k
drawn with the same sampler seeds (paired). With d_k = t_k - r_k (or t - r_k for a deterministic
test) per pixel and channel:

**The unbiased squared error** (:func:`unbiased_mse`). The plain MSE of the mean difference d has
E[d^2] = e^2 + Var(d): it grows with the reference's noise. Two *independent* passes k != j have
E[d_k d_j] = e^2, so the U-statistic over all pairs of passes

    U = sum_{k != j} n_k n_j d_k d_j / sum_{k != j} n_k n_j = (S1^2 - S2) / (N^2 - Q),
    S1 = sum n_k d_k, S2 = sum n_k^2 d_k^2, Q = sum n_k^2,

is unbiased for the squared error e^2 of the term itself, per pixel and channel (it equals d^2 less
the between-pass estimate of Var(d), Hoeffding 1948; the two-halves estimator mean((t - r1)(t - r2))
is its special case of two passes, with more variance). Its mean over the compared pixels is the
headline ``mse_unbiased`` and its square root ``rmse_unbiased``; the interval is the leave-one-pass-out
jackknife (:mod:`.intervals`), which keeps the pairing of test and reference.

**The plain metrics** (MAE, CIEDE2000 mean, HDR-FLIP mean) stay as secondary numbers: they include the
noise (their expectation rises with it). Their intervals (the noise of the number, not its bias):
MAE by the leave-one-pass-out jackknife over every pixel; CIEDE2000 and HDR-FLIP, which cost seconds
per 640x360 evaluation, by a grouped jackknife (:data:`~.intervals.JACKKNIFE_GROUPS` pass groups) on
tiles of the image (:func:`tiled_jackknife`): the image mean is a sum over tiles S_t, so its
variance is sum_t Cov(S_t, S) = sum_t Cov(S_t, N_t), N_t the sum over the tile and the pixels within
``neighbour`` of it, beyond which the map's values covary too little to count (measured, see
:data:`FLIP_NEIGHBOUR`; the passes' pixels themselves are independent: box reconstruction
filter). Each term is a jackknife covariance, estimated on the :data:`TOP_TILES` noisiest tiles (by the summed variance of the difference) exactly and on
:data:`DRAWN_TILES` drawn from the rest, weighted by the share they stand for. HDR-FLIP's spatial
filters see :data:`FLIP_PAD` pixels of context around each tile's neighbourhood, which is
:data:`FLIP_NEIGHBOUR` pixels wide; CIEDE2000 is per pixel (neighbourhood 0). Images of at most
``TOP_TILES + DRAWN_TILES`` tiles are done whole.

References
----------
Hoeffding, W. (1948). A class of statistics with asymptotically normal distribution. Ann. Math.
Statist. 19(3), 293-325.
"""

from __future__ import annotations

import numpy as np

from . import intervals as I

TILE = 16  # pixels per side of a tile of the tiled jackknife
TOP_TILES = 16  # the noisiest tiles, always evaluated
DRAWN_TILES = 32  # tiles drawn at random from the rest (weights n_rest / DRAWN_TILES)
# context pixels around a tile for HDR-FLIP's filters, which reach 10 (flip.support_radius): on the
# default scene (320x180, 16 spp) the half-widths with 8 equal those with 10 within 0.1 % for deep, fog,
# specular and reflection at 0.69x the FLIP time; 4 moved reflection's by 10 %
FLIP_PAD = 8
# pixels around a tile whose HDR-FLIP values covary with the tile's (FLIP's filters smear one pixel's
# noise over its neighbours' values). Fog at 640x360, 16 spp, every tile evaluated: the rms stated SE
# over 48 seeds is 0.000499 with none (the tiles' variances alone), 0.000541 with 2, 0.000554 with 4,
# 0.000559 with 6, 0.000561-0.000562 with 8 to 12 (seed SD 0.000546); specular over 20 seeds 0.000556,
# 0.000601, 0.000613, 0.000616-0.000617 (seed SD 0.000611). 4 holds 97 % of the variance that 8 does
# at 0.7x its pixels. CIEDE2000's values share no noise (the same SE with 0 and with 8)
FLIP_NEIGHBOUR = 4
TILE_SEED = 20240611  # seed of the tile draw (a fixed one: the same inputs give the same interval)


def _diffs(test_passes, test, ref_passes, mask) -> np.ndarray:
    """(K, M, C) per-pass differences over the selected pixels."""
    r = I.stack_passes(ref_passes, mask)
    if test_passes is None:  # a deterministic test, the same against every pass
        return I.stack_passes([test], mask) - r
    t = I.stack_passes(test_passes, mask)
    t -= r
    return t


def unbiased_mse(d: np.ndarray, counts) -> float:
    """The U-statistic (S1^2 - S2) / (N^2 - Q), averaged over entries (see the module doc).

    ``d``: (K, ...) per-pass differences; needs K >= 2.
    """
    n = np.asarray(counts, np.float64).reshape((-1,) + (1,) * (d.ndim - 1))
    N, Q = float(n.sum()), float((n ** 2).sum())
    S1 = np.sum(n * d, axis=0)
    S2 = np.sum((n * d) ** 2, axis=0)
    return float(np.mean(S1 ** 2 - S2) / (N * N - Q))


def error_intervals(test_passes, test, ref_passes, counts, mask) -> dict[str, I.Interval]:
    """``mse_unbiased``, ``rmse_unbiased``, ``mae`` (includes noise) and ``mean_signed_error`` of a
    comparison, each with its interval from the passes (leave-one-pass-out jackknife; batch means for
    the mean signed error, which is a mean of per-pass means, so the correlation of R, G and B and of
    neighbouring pixels is in it)."""
    counts = tuple(int(c) for c in counts)
    K, spp = len(counts), int(sum(counts))
    d = _diffs(test_passes, test, ref_passes, mask)
    n = np.asarray(counts, np.float64).reshape((-1,) + (1,) * (d.ndim - 1))
    N, Q = float(n.sum()), float((n ** 2).sum())
    nd = n * d
    S1, S2 = nd.sum(0), (nd ** 2).sum(0)
    mse = float(np.mean(S1 ** 2 - S2) / (N * N - Q))
    mae = float(np.mean(np.abs(S1 / N)))
    if K >= 3:
        n1 = n.ravel()
        den = (N - n1) ** 2 - (Q - n1 ** 2)
        # (S1 - a)^2 - (S2 - a^2) = (S1^2 - S2) - 2 S1 a + 2 a^2 with a = n_k d_k: one product per pass
        a = nd.reshape(K, -1)
        num = (float(np.mean(S1 ** 2 - S2))
               + (2.0 * np.einsum("ij,ij->i", a, a) - 2.0 * (a @ S1.ravel())) / S1.size)
        loo_mse = [float(num[k] / den[k]) for k in range(K)]
        loo_mae = [float(np.mean(np.abs((S1 - nd[k]) / (N - n1[k])))) for k in range(K)]
    else:
        loo_mse = loo_mae = []
    method = f"leave-one-pass-out jackknife over {K} passes"
    iv_mse = I.jackknife(mse, loo_mse, K, spp=spp, method=method + ", U-statistic over pairs of passes")
    per_pass = np.mean(d.reshape(K, -1), axis=1)
    return {"mse_unbiased": iv_mse, "rmse_unbiased": iv_mse.sqrt(),
            "mae": I.jackknife(mae, loo_mae, K, spp=spp, method=method),
            "mean_signed_error": I.from_passes(per_pass, counts, spp=spp)}


def _tiles(mask: np.ndarray, score: np.ndarray) -> tuple[list[tuple[int, int]], np.ndarray]:
    """The tiles (top-left corners) to evaluate and their weights (see the module doc)."""
    H, W = mask.shape
    corners, scores = [], []
    for y in range(0, H, TILE):
        for x in range(0, W, TILE):
            m = mask[y:y + TILE, x:x + TILE]
            if m.any():
                corners.append((y, x))
                scores.append(float(np.sum(score[y:y + TILE, x:x + TILE][m])))
    if len(corners) <= TOP_TILES + DRAWN_TILES:
        return corners, np.ones(len(corners))
    order = np.argsort(-np.asarray(scores), kind="stable")
    top, rest = order[:TOP_TILES], order[TOP_TILES:]
    drawn = np.sort(np.random.default_rng(TILE_SEED).choice(rest, DRAWN_TILES, replace=False))
    pick = np.concatenate([top, drawn])
    w = np.concatenate([np.ones(TOP_TILES), np.full(DRAWN_TILES, rest.size / DRAWN_TILES)])
    return [corners[i] for i in pick], w


def _crop(img: np.ndarray, corners, pad: int) -> np.ndarray:
    """(T, TILE + 2 pad, TILE + 2 pad, ...) crops around the tiles (edges replicated)."""
    widths = ((pad, pad + TILE), (pad, pad + TILE)) + ((0, 0),) * (img.ndim - 2)
    P = np.pad(img, widths, mode="edge" if img.dtype != bool else "constant")
    s = TILE + 2 * pad
    return np.stack([P[y:y + s, x:x + s] for y, x in corners])


def _mosaic(crops: np.ndarray) -> np.ndarray:
    """(T, s, s, C) crops side by side in one image (rows of ceil(sqrt T)), so a map is one call."""
    T, s = crops.shape[:2]
    cols = int(np.ceil(np.sqrt(T)))
    rows = -(-T // cols)
    full = np.zeros((rows * cols,) + crops.shape[1:], crops.dtype)
    full[:T] = crops
    return full.reshape(rows, cols, s, s, -1).transpose(0, 2, 1, 3, 4).reshape(rows * s, cols * s, -1)


def _unmosaic(img: np.ndarray, T: int, s: int) -> np.ndarray:
    rows, cols = img.shape[0] // s, img.shape[1] // s
    return img.reshape(rows, s, cols, s).transpose(0, 2, 1, 3).reshape(rows * cols, s, s)[:T]


def tiled_jackknife(map_fn, full: float, test_passes, test, ref_passes, counts, mask, score, *,
                    pad: int = 0, neighbour: int = 0, groups: int = I.JACKKNIFE_GROUPS) -> I.Interval:
    """Interval of the image mean of ``map_fn(test, ref)`` (a per-pixel map) over ``mask``.

    ``full`` is that mean on the whole image (the value); ``score`` (H, W) the per-pixel noise that
    ranks the tiles (e.g. the summed variance of the difference); ``pad`` the context pixels the map
    needs around the pixels it is exact at; ``neighbour`` the pixels around a tile whose values covary
    with the tile's (module doc). Grouped jackknife over the passes: each group of passes is left out on
    both sides at once (paired), and var = (G - 1) / G sum_t w_t sum_g (S_gt - S_t)(N_gt - N_t) / M^2.
    """
    counts = np.asarray(counts, np.float64)
    K, M = counts.size, int(mask.sum())
    gs = I.pass_groups(K, groups)
    method = (f"jackknife over {len(gs)} groups of {K} passes on tiles of {TILE}x{TILE} pixels"
              + (f" with their {neighbour}-pixel neighbourhoods" if neighbour else ""))
    if len(gs) < 2 or M == 0:
        return I.Interval(float(full), np.inf, K, method, spp=int(counts.sum()))
    corners, w = _tiles(mask, np.asarray(score, np.float64))
    ctx = pad + neighbour  # crop margin around a tile
    s = TILE + 2 * ctx
    sel = _crop(mask, corners, ctx)

    def sums(passes):  # per group: sum of n_k x_k over its passes, on the crops
        c = [_crop(np.asarray(p, np.float64), corners, ctx) for p in passes]
        return [sum(counts[k] * c[k] for k in g) for g in gs], sum(counts[k] * c[k] for k in range(K))

    r_g, r_all = sums(ref_passes)
    if test_passes is not None:
        t_g, t_all = sums(test_passes)
    else:
        t_fixed = _crop(np.asarray(test, np.float64), corners, ctx)
    N = counts.sum()
    G, T = len(gs), len(corners)
    Ng = [N - counts[g].sum() for g in gs]
    tests = [t_fixed if test_passes is None else (t_all - t_g[i]) / Ng[i] for i in range(G)]
    refs = [(r_all - r_g[i]) / Ng[i] for i in range(G)]
    # every group's crops in one mosaic, so the map is one call (HDR-FLIP costs ~0.6 s a call on top
    # of its per-pixel time: 8 calls on 48 tiles took twice one call on all of them); each crop keeps
    # its own context of ``pad`` pixels, as within one group's mosaic
    f = _unmosaic(np.asarray(map_fn(_mosaic(np.concatenate(tests)), _mosaic(np.concatenate(refs))),
                             np.float64), G * T, s).reshape(G, T, s, s)
    f = np.where(sel[None], f, 0.0)
    tile, near = slice(ctx, ctx + TILE), slice(pad, s - pad)
    S = np.sum(f[:, :, tile, tile], axis=(2, 3))  # (G, T) tile sums with each group left out
    Nb = np.sum(f[:, :, near, near], axis=(2, 3))  # ... and the sums over their neighbourhoods
    cov_tiles = (G - 1) / G * np.sum((S - S.mean(0)) * (Nb - Nb.mean(0)), axis=0)
    var = float(np.sum(w * cov_tiles)) / (M * M)
    if var <= 0.0:  # covariances cancelling the variances: no neighbourhood to trust, tiles alone
        var = float(np.sum(w * (G - 1) / G * np.sum((S - S.mean(0)) ** 2, axis=0))) / (M * M)
        method += " (neighbourhood covariance not positive: tile variances alone)"
    if np.any(w != 1.0):
        method += f" ({TOP_TILES} noisiest and {DRAWN_TILES} drawn of {int(round(w.sum()))} tiles)"
    return I.Interval(float(full), I.t_quantile(G - 1) * float(np.sqrt(var)), K, method,
                      spp=int(N), dof=G - 1)
