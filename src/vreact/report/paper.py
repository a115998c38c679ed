"""The paper's numbers as docs/paper.md gives them (the repository's one source of them; a
test parses its tables and checks that they equal :data:`PAPER`): success rates in %,
errors in m, m/s, m/s^2, keyed by experiment name (:data:`vreact.experiments.EXPERIMENTS`).
The report puts them under this re-implementation's numbers."""

from __future__ import annotations

from typing import Any

PAPER: dict[str, Any] = {
    # docs/paper.md "Main table" (the paper's Tab. "Quantitative results"):
    # method -> N -> (mean, std over 3 runs); model-free: only its best.
    "main": {
        "cpp": {
            100000: (22.92, 2.3),
            10000: (22.57, 2.0),
            1000: (21.04, 1.2),
            100: (18.72, 1.8),
            10: (10.86, 0.5),
        },
        "cpp-kf": {
            100000: (23.22, 1.29),
            10000: (22.78, 0.90),
            1000: (21.88, 0.79),
            100: (19.29, 0.81),
            10: (12.17, 1.2),
        },
        "modelfree": {None: (4.54, 2.3)},
        "me-uniform": {
            100000: (6.12, 0.7),
            10000: (6.11, 0.7),
            1000: (6.00, 0.5),
            100: (5.99, 0.5),
            10: (5.12, 1.0),
        },
        "ours-uniform": {
            100000: (26.01, 1.3),
            10000: (25.47, 1.3),
            1000: (23.61, 1.5),
            100: (20.65, 0.93),
            10: (10.58, 1.1),
        },
        "ours-full": {
            100000: (29.34, 0.9),
            10000: (29.26, 1.4),
            1000: (29.12, 0.8),
            100: (29.14, 0.8),
            10: (24.72, 1.6),
        },
        "oracle": {
            100000: (68.67, 1.9),
            10000: (76.00, 0.0),
            1000: (78.67, 1.9),
            100: (66.00, 3.3),
            10: (49.33, 10.5),
        },
    },
    # docs/paper.md "Other tables": difficulty (Ours uniform AS / Ours full), and the
    # share of test throws per difficulty (43% / 33% / 24%)
    "difficulty": {
        "proportion": {"easy": 43.0, "medium": 33.0, "difficult": 24.0},
        "ours-uniform": {"easy": 46.4, "medium": 18.4, "difficult": 1.2},
        "ours-full": {"easy": 51.9, "medium": 20.7, "difficult": 1.6},
    },
    # docs/paper.md "Other tables": mobility 100/80/60/40/20% of the maximum acceleration
    "mobility": {
        "ours-uniform": {1.0: 26.0, 0.8: 23.6, 0.6: 16.0, 0.4: 10.5, 0.2: 3.3},
        "ours-full": {1.0: 29.3, 0.8: 25.1, 0.6: 18.4, 0.4: 10.5, 0.2: 3.5},
    },
    # docs/paper.md "Other tables": camera GT / Est / Fixed (camera modes oracle/agent/fixed)
    "camera": {
        "ours-uniform": {"oracle": 54.7, "agent": 26.0, "fixed": 18.6},
        "ours-full": {"oracle": 59.3, "agent": 29.3, "fixed": 20.2},
    },
    # docs/paper.md "Other tables": unseen categories (the full model), mean +- std
    "unseen": {"ours-full": {"unseen": (29.12, 0.9)}},
    # docs/paper.md "Forecast error" (L2, the means), ours vs CPP
    "forecast-error": {
        "ours": {"position": 0.644, "velocity": 0.037, "acceleration": 0.007},
        "cpp": {"position": 0.686, "velocity": 0.148, "acceleration": 0.007},
    },
    # docs/paper.md "Other tables": per-category success ranged over [0.0, 61.2] (uniform
    # AS) and [0.0, 65.9] (full) (the paper's table has icons, not names, as column heads)
    "category": {"ours-uniform": {"range": (0.0, 61.2)}, "ours-full": {"range": (0.0, 65.9)}},
    # docs/paper.md "Claims without numbers": longer horizons than H = 3 did worse; the noise
    # and horizon results
    # are figures in the paper, with no numbers
    "horizon": None,
    "noise": None,
}

# Results the paper shows only as a figure: what the figure says.
PAPER_FIGURES = {
    "noise": "success decreases with more noise",
    "horizon": "longer than H = 3 did worse",
}
