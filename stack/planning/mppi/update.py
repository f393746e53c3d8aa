"""The MPPI update of the control sequence: the softmax-weighted average of the samples with the
control-cost term, the Savitzky-Golay smoothing and the warm-start shift (Nav2's optimizer)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.signal import savgol_coeffs


def softmax_weights(costs: np.ndarray, temperature: float) -> np.ndarray:
    """(B,) weights ``exp(-(c - min c) / temperature)`` normalised to sum 1 (the minimum is subtracted so
    the exponentials cannot underflow to all zeros)."""
    e = np.exp(-(costs - costs.min()) / temperature)
    return e / e.sum()


def control_cost(mean: np.ndarray, samples: np.ndarray, std: np.ndarray, gamma: float) -> np.ndarray:
    """(B,) the information-theoretic control cost ``gamma / std^2 * sum_t u_t . (v_t - u_t)`` of each
    sample ``samples`` (B, T, C) around the mean sequence ``mean`` (T, C); ``std`` (C,) the noise's."""
    scale = gamma / np.asarray(std, dtype=float) ** 2
    return np.einsum("tc,btc,c->b", mean, samples - mean[None], scale)


def weighted_update(
    mean: np.ndarray,
    samples: np.ndarray,
    costs: np.ndarray,
    *,
    std: np.ndarray,
    gamma: float,
    temperature: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The new mean sequence (T, C) = the softmax-weighted average of ``samples`` (B, T, C) with
    ``costs`` (B,) plus the control cost; also returns the weights (B,)."""
    total = costs + control_cost(mean, samples, std, gamma)
    w = softmax_weights(total, temperature)
    return np.einsum("b,btc->tc", w, samples), w


@lru_cache(maxsize=8)
def _coeffs(window: int, order: int) -> np.ndarray:
    return savgol_coeffs(window, order)


def savitzky_golay(sequence: np.ndarray, history: np.ndarray, window: int, order: int) -> np.ndarray:
    """Smooth each column of ``sequence`` (T, C) with a Savitzky-Golay filter; the commands already sent
    ``history`` (H, C), oldest first, pad the start, the last step is repeated past the end."""
    half = window // 2
    c = _coeffs(window, order)
    head = (
        history[-half:]
        if len(history) >= half
        else np.vstack([np.repeat(sequence[:1], half - len(history), axis=0), history])
    )
    padded = np.vstack([head, sequence, np.repeat(sequence[-1:], half, axis=0)])
    out = np.empty_like(sequence)
    for j in range(sequence.shape[1]):
        out[:, j] = np.convolve(padded[:, j], c[::-1], mode="valid")
    return out


def shift(sequence: np.ndarray, steps: int) -> np.ndarray:
    """The sequence (T, C) advanced by ``steps`` (>= 0), its last control repeated at the end."""
    if steps <= 0:
        return sequence.copy()
    steps = min(steps, len(sequence) - 1)
    return np.vstack([sequence[steps:], np.repeat(sequence[-1:], steps, axis=0)])
