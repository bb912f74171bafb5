"""The paper's claims, the per-seed figure that measures each, and the verdict rule.

Verdict rule: a claim "agrees" only when the trained networks differ from EVERY null model
in the paper's direction, by a Wilcoxon signed-rank test paired over seeds (ties as ties),
and its worst p over the nulls passes the Holm-Bonferroni threshold across the table's
claims at alpha 0.05. Otherwise it is "not shown", with the figures beside it. No verdict is
written anywhere else: `claims_table()` is the only place one is made, and only from the
numbers.
"""
from dataclasses import dataclass

import numpy as np

from . import stats
from .nulls import NULLS

AGREES, NOT_SHOWN = "agrees", "not shown"


@dataclass(frozen=True)
class Claim:
    key: str
    claim: str            # what is tested, in our words
    paper: str            # the paper's statement (section / figure)
    metric: str           # a key of measures.per_seed
    direction: int        # +1: the paper's direction is higher than the nulls, -1: lower
    unit: str = "share"   # "share" (printed as %), "count" or "number"
    ablations: tuple = ()  # keys of measures.per_seed shown beside it


CLAIMS = (
    Claim("fig4_execution_II", "after II, commands are executed nearest their own target",
          "Fig. 4: 5/6 iterative (PAINT nearest CUT) and 6/6 non-iterative on the diagonal",
          "accuracy_after_II", +1, ablations=("language_only_accuracy_after_II", "vision_only_accuracy_after_II")),
    Claim("fig4_paint_cut", "after II, PAINT's produced movement is nearest CUT (the paper's one error)",
          "Fig. 4a: PAINT nearest CUT", "fig4_PAINT_nearest_CUT", +1),
    Claim("fig7_execution_III", "after III, USE/MAKE commands are executed nearest their own target",
          "Fig. 7: 6/6 and 6/6 on the diagonal", "accuracy_after_III_abstract", +1,
          ablations=("language_only_accuracy_after_III", "vision_only_accuracy_after_III")),
    Claim("III_improves", "execution improves from II to III (accuracy after III minus after II, per seed)",
          "Sect. 6.4.1: 'performance ... improves after the third stage'", "III_minus_II_accuracy", +1, "number"),
    Claim("words_steer", "the words alone steer the arm (features silent, after II)",
          "Sect. 5.1: the robot translates a linguistic command into a behaviour",
          "language_only_accuracy_after_II", +1),
    Claim("fig5_noun_hidden", "noun test after II: hidden state nearest the seen object's command (T0/5/11 mean)",
          "Fig. 5: 'CHOP HAMMER' clusters with 'CHOP KNIFE'", "noun_after_II_hidden_seen", +1),
    Claim("fig6_verb_hidden", "verb test after II: hidden state nearest the seen object's command",
          "Fig. 6: 'DRAW KNIFE' clusters with 'CHOP KNIFE'", "verb_after_II_hidden_seen", +1),
    Claim("fig8_noun_hidden", "noun test after III: hidden state nearest the seen object's command",
          "Fig. 8: 'USE HAMMER' clusters with 'USE KNIFE'", "noun_after_III_hidden_seen", +1),
    Claim("noun_behaviour", "noun test after II: the movement follows the seen object more than the word",
          "Sect. 6.3.2: the perceptual input triggers the behaviour expected with the object",
          "noun_after_II_seen_minus_word", +1, "number"),
    Claim("verb_behaviour", "verb test after II: the movement follows the seen object more than the verb",
          "Sect. 6.3.2: 'the perceptual input is stronger than the linguistic one'",
          "verb_after_II_seen_minus_word", +1, "number"),
    Claim("noun_III_behaviour", "noun test after III: the movement follows the seen object more than the word",
          "Sect. 6.4.2: 'the robot executes the actions elicited by the seen objects'",
          "noun_after_III_seen_minus_word", +1, "number"),
    Claim("conflict_behaviour", "clean conflict after II (both words name another pair, 'HIT HAMMER' seeing "
          "KNIFE): the movement follows the seen object more than the words", "not tested in the paper "
          "(its tests are two cues against one); the paper's reading predicts the seen object",
          "conflict_after_II_seen_minus_word", +1, "number"),
    Claim("conflict_hidden", "clean conflict after II: hidden state nearest the seen object's command",
          "not tested in the paper; its reading predicts the seen object", "conflict_after_II_hidden_seen", +1),
    Claim("fig9_overlap", "II and III hidden trajectories of one action overlap (distance ratio same / different)",
          "Fig. 9: II and III activations 'almost fully overlap'", "fig9_overlap_ratio", -1, "number"),
)


def tested(claim, trained, nulls):
    """One claim's row before the table's correction. trained: (S,) array; nulls: {null
    name: (S,) array}. worst_p: the largest p over the nulls (every null must be beaten)."""
    tests = {name: stats.paired_test(trained, nulls[name]) for name in NULLS if name in nulls}
    direction = {name: bool(np.sign(t["mean_difference"]) == claim.direction) for name, t in tests.items()}
    every_null = len(tests) == len(NULLS) and all(direction.values())
    worst_p = max((t["p"] for t in tests.values()), default=1.0) if every_null else 1.0
    return {"key": claim.key, "claim": claim.claim, "paper": claim.paper, "metric": claim.metric,
            "direction": claim.direction, "unit": claim.unit,
            "trained": stats.t_interval(trained),
            "nulls": {name: stats.t_interval(x) for name, x in nulls.items()},
            "tests": tests, "in_direction": direction, "worst_p": worst_p}


def judge(rows, alpha=stats.ALPHA):
    """The verdicts of one table: Holm-Bonferroni across its rows' worst p's."""
    holm = stats.holm({row["key"]: row["worst_p"] for row in rows}, alpha)
    for row in rows:
        rejected, threshold = holm[row["key"]]
        row["holm_threshold"] = threshold
        row["beats_null"] = {name: bool(ok and row["tests"][name]["p"] < threshold)
                             for name, ok in row["in_direction"].items()}
        row["verdict"] = AGREES if rejected else NOT_SHOWN
    return rows


def verdict(claim, trained, nulls):
    """One claim judged alone (a table of one: its threshold is alpha itself)."""
    return judge([tested(claim, trained, nulls)])[0]


def claims_table(measured, alpha=stats.ALPHA):
    """measured: {"trained": per_seed dict, null name: per_seed dict} -> list of rows."""
    rows = []
    for c in CLAIMS:
        if c.metric not in measured["trained"]:
            continue
        row = tested(c, measured["trained"][c.metric], {n: measured[n][c.metric] for n in NULLS if n in measured})
        row["ablations"] = {a: stats.t_interval(measured["trained"][a]) for a in c.ablations}
        rows.append(row)
    return judge(rows, alpha)
