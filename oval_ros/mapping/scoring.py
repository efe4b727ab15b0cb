"""Frontier scoring of the paper (Sec. III-A, Eq. 2-3) and the frontier choice.

Each term is its own function: the distance factor o_d, the semantic factor o_s and the
footprint factor o_f; score(F) = o_d(F) + o_s(F) + o_f(F), and P(F) ∝ score(F) is read
as a softmax over the scores (the scores can be negative) or, by default, its argmax.

The kernel: the paper writes the isotropic Gaussian density N(x; μ, σI) and gives
"Σ = 1e6" without units. We read Σ as a variance in mm², i.e. σ = 1 m, and use the
unnormalised kernel g = exp(-‖x − μ‖² / (2σ²)) so that A_d, A_s, A_f are the peak values
of the terms; the normalised density (``normalised_kernel=True``) only multiplies every
term by 1 / (2πσ²), which with equal σ (the paper's setting) scales all scores alike.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

from oval_ros.mapping.frontiers import Frontier, frontier_positions

FloatArray = NDArray[np.float64]
DEFAULT_COOCCURRENCE = Path(__file__).resolve().parent.parent / "data" / "cooccurrence.yaml"


class Choice(Enum):
    """How a frontier is drawn from the scores."""

    ARGMAX = "argmax"
    SOFTMAX = "softmax"


@dataclass(frozen=True)
class ScoringConfig:
    """The paper's constants (A_d = 1, A_s = 0.5, A_f = 1, Σ = 1e6 mm² → σ = 1 m).

    ``d_th`` (not given in the paper) defaults to 5 m, the depth camera's range: the
    distance bonus is meant for frontiers the robot could have just looked at; with
    σ_d = 1 m the kernel is already < 4e-6 there, so d_th only matters for larger σ_d.
    """

    a_d: float = 1.0
    a_s: float = 0.5
    a_f: float = 1.0
    sigma_d: float = 1.0
    sigma_s: float = 1.0
    sigma_f: float = 1.0
    d_th: float = 5.0
    use_distance: bool = True
    use_semantic: bool = True
    use_footprint: bool = True
    normalised_kernel: bool = False
    choice: Choice = Choice.ARGMAX
    temperature: float = 0.1


def gaussian_kernel(
    p: ArrayLike, mu: ArrayLike, sigma: float, normalised: bool = False
) -> FloatArray:
    """g(P; μ, σ) = exp(-‖P − μ‖² / (2σ²)), the paper's N(P; μ, σI) up to 1/(2πσ²).

    ``p`` (N, 2) and ``mu`` (M, 2) → (N, M); with ``normalised`` the 2-D density.
    """
    a = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(mu, dtype=np.float64).reshape(-1, 2)
    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    g = np.exp(-d2 / (2.0 * sigma * sigma))
    return g / (2.0 * math.pi * sigma * sigma) if normalised else g


def distance_term(p_f: ArrayLike, p_t: ArrayLike, cfg: ScoringConfig) -> FloatArray:
    """o_d(F) = A_d · g(P_F; P_t, σ_d) · 1[‖P_F − P_t‖ ≤ d_th].

    P_F: frontier positions (N, 2); P_t: the robot's position now (2,).
    """
    pf = np.asarray(p_f, dtype=np.float64).reshape(-1, 2)
    pt = np.asarray(p_t, dtype=np.float64).reshape(1, 2)
    g = gaussian_kernel(pf, pt, cfg.sigma_d, cfg.normalised_kernel)[:, 0]
    inside = np.linalg.norm(pf - pt, axis=1) <= cfg.d_th
    return cfg.a_d * g * inside


def semantic_term(
    p_f: ArrayLike, x_k: ArrayLike, p_goal_s: ArrayLike, cfg: ScoringConfig
) -> FloatArray:
    """o_s(F) = A_s · Σ_k g(P_F; X_k, σ_s) · P(G_t, S_k).

    X_k: positions (K, 2) of the remembered objects; p_goal_s: P(G_t, S_k) for each (K,).
    """
    pf = np.asarray(p_f, dtype=np.float64).reshape(-1, 2)
    xk = np.asarray(x_k, dtype=np.float64).reshape(-1, 2)
    pk = np.asarray(p_goal_s, dtype=np.float64).reshape(-1)
    if xk.shape[0] != pk.shape[0]:
        raise ValueError("one co-occurrence probability per remembered object is needed")
    if xk.shape[0] == 0:
        return np.zeros(pf.shape[0])
    g = gaussian_kernel(pf, xk, cfg.sigma_s, cfg.normalised_kernel)
    return cfg.a_s * (g @ pk)


def footprint_term(p_f: ArrayLike, p_tau: ArrayLike, cfg: ScoringConfig) -> FloatArray:
    """o_f(F) = −A_f · Σ_τ g(P_F; P_τ, σ_f) over the past positions P_τ, τ = 0..t."""
    pf = np.asarray(p_f, dtype=np.float64).reshape(-1, 2)
    tr = np.asarray(p_tau, dtype=np.float64).reshape(-1, 2)
    if tr.shape[0] == 0:
        return np.zeros(pf.shape[0])
    g = gaussian_kernel(pf, tr, cfg.sigma_f, cfg.normalised_kernel)
    return -cfg.a_f * g.sum(axis=1)


class CooccurrenceTable:
    """P(G, S) from object groups: the fraction of groups matching the goal G that also
    match the label S (see oval_ros/data/cooccurrence.yaml for the matching rule)."""

    def __init__(self, groups: dict[str, list[str]], aliases: dict[str, str] | None = None):
        self.groups = {g: [m.strip().lower() for m in ms] for g, ms in groups.items()}
        forms: dict[str, set[str]] = {}
        for members in self.groups.values():
            for m in members:
                forms.setdefault(m, {m})
        for alias, target in (aliases or {}).items():
            forms.setdefault(target.strip().lower(), {target.strip().lower()}).add(
                alias.strip().lower()
            )
        # One whole-word pattern per canonical member: any of its forms, optional plural.
        self._patterns = {
            m: re.compile(
                r"\b(?:" + "|".join(re.escape(f) for f in sorted(fs, key=len, reverse=True))
                + r")(?:e?s)?\b"
            )
            for m, fs in forms.items()
        }

    @classmethod
    def load(cls, path: str | Path = DEFAULT_COOCCURRENCE) -> CooccurrenceTable:
        """Read a table from YAML with ``groups`` (name: [members]) and optional ``aliases``."""
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
        if not isinstance(data, dict) or not isinstance(data.get("groups"), dict):
            raise ValueError(f"{path}: expected a mapping with a 'groups' mapping")
        return cls(data["groups"], data.get("aliases") or {})

    @functools.lru_cache(maxsize=4096)  # noqa: B019 - tables live for the whole process
    def groups_of(self, label: str) -> frozenset[str]:
        """Names of the groups that have a member occurring in ``label``."""
        text = " ".join(label.lower().replace("_", " ").split())
        members = {m for m, pat in self._patterns.items() if pat.search(text)}
        return frozenset(g for g, ms in self.groups.items() if members.intersection(ms))

    def probability(self, goal: str, label: str) -> float:
        """P(G, S) = |groups(G) ∩ groups(S)| / |groups(G)|, 0 when no group matches G."""
        g = self.groups_of(goal)
        if not g:
            return 0.0
        return len(g & self.groups_of(label)) / len(g)


def score_frontiers(
    positions: ArrayLike,
    robot_xy: ArrayLike,
    trajectory: ArrayLike,
    objects: list[tuple[tuple[float, float], str]],
    goal: str,
    table: CooccurrenceTable,
    cfg: ScoringConfig | None = None,
) -> FloatArray:
    """score(F) = o_d + o_s + o_f (the enabled terms) for frontier positions (N, 2).

    ``objects``: remembered (position xy, label) pairs; ``trajectory``: past positions.
    """
    c = cfg or ScoringConfig()
    pf = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    score = np.zeros(pf.shape[0])
    if c.use_distance:
        score += distance_term(pf, robot_xy, c)
    if c.use_semantic and objects:
        xk = np.array([o[0] for o in objects], dtype=np.float64)
        pk = np.array([table.probability(goal, o[1]) for o in objects])
        score += semantic_term(pf, xk, pk, c)
    if c.use_footprint:
        score += footprint_term(pf, trajectory, c)
    return score


def softmax(scores: ArrayLike, temperature: float) -> FloatArray:
    """exp(score / T) normalised (shifted by the max for stability)."""
    if not temperature > 0.0:
        raise ValueError("temperature must be > 0")
    s = np.asarray(scores, dtype=np.float64) / temperature
    e = np.exp(s - s.max())
    return e / e.sum()


def choose_index(
    scores: ArrayLike, cfg: ScoringConfig, rng: np.random.Generator | None = None
) -> int:
    """Index of the chosen frontier: argmax (ties → lowest index) or a softmax draw."""
    s = np.asarray(scores, dtype=np.float64)
    if s.size == 0:
        raise ValueError("no frontier to choose from")
    if cfg.choice is Choice.ARGMAX:
        return int(np.argmax(s))
    if rng is None:
        raise ValueError("softmax choice needs a seeded numpy Generator")
    return int(rng.choice(s.size, p=softmax(s, cfg.temperature)))


def choose_frontier(
    frontiers: list[Frontier],
    robot_xy: ArrayLike,
    trajectory: ArrayLike,
    objects: list[tuple[tuple[float, float], str]],
    goal: str,
    table: CooccurrenceTable,
    cfg: ScoringConfig | None = None,
    rng: np.random.Generator | None = None,
) -> Frontier:
    """The frontier picked by OVAL's score."""
    c = cfg or ScoringConfig()
    scores = score_frontiers(
        frontier_positions(frontiers), robot_xy, trajectory, objects, goal, table, c
    )
    return frontiers[choose_index(scores, c, rng)]


def nearest_frontier(
    frontiers: list[Frontier], robot_xy: ArrayLike, path_lengths: ArrayLike | None = None
) -> Frontier:
    """The 'nearest frontier' baseline: the shortest path length when given (inf =
    unreachable), else Euclidean distance; ties → lowest id."""
    if not frontiers:
        raise ValueError("no frontier to choose from")
    if path_lengths is not None:
        d = np.asarray(path_lengths, dtype=np.float64)
    else:
        d = np.linalg.norm(frontier_positions(frontiers) - np.asarray(robot_xy), axis=1)
    return frontiers[int(np.argmin(d))]
