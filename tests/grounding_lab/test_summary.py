"""results/report.md's prose quotes the counts of the lexicon that was evaluated, not the
paper's, and its section beyond the paper's lexicon comes from generalise.sh's JSON. Pure: a small lexicon's
evaluation and evidence are written here by hand (4 tools, 8 actions, so no count of it is one
of the paper lexicon's 6, 12, 24 or 132), nothing is trained."""
import json
import re
from collections import defaultdict

from grounding_lab import lexicon_report
from grounding_lab.summary import (
    Counts,
    evidence_sections,
    generalisation_section,
    sensitivity_section,
    stage_one_section,
)

TOOLS = ("AXE", "ROD", "CUP", "PEG")
ITERATIVE, NON_ITERATIVE = ("HEW", "POKE", "STIR", "TAP"), ("SPLIT", "PUSH", "FILL", "PIN")
TRIALS = 8 * 6          # every action against the actions of the three other tools
IV = {"mean": 0.5, "ci95": [0.4, 0.6]}


def small_evaluation():
    """The parts of evaluation.json that hold counts, for the small lexicon."""
    gray = lambda rows, cols: {"rows": list(rows), "cols": list(cols)}
    return {"fig4": {"iterative": gray([f"{a} {t}" for a, t in zip(ITERATIVE, TOOLS)], ITERATIVE),
                     "non_iterative": gray([f"{a} {t}" for a, t in zip(NON_ITERATIVE, TOOLS)], NON_ITERATIVE)},
            "fig7": {"iterative": gray([f"USE {t}" for t in TOOLS], ITERATIVE),
                     "non_iterative": gray([f"MAKE {t}" for t in TOOLS], NON_ITERATIVE)},
            "incompatible": {k: {"trials_per_seed": TRIALS}
                             for k in ("noun_after_II", "verb_after_II", "noun_after_III")},
            "fig5": {"observations": ["HEW AXE", "HEW ROD (sees AXE)"]},
            "fig6": {"observations": ["HEW AXE", "STIR AXE (sees AXE)"]},
            "fig8": {"observations": ["USE AXE", "USE ROD (sees AXE)"]}}


def preset(stage_one):
    per_seed = {"accuracy_after_II": [1, 1, 1], "fig4_paper_pattern": [0, 0, 0], "fig7_paper_pattern": [0, 0, 0]}
    conditions = ("trained", "untrained", "stage_I_only", "shuffled_labels")
    return {"config": {"stage_one": stage_one}, "intervals": {c: defaultdict(lambda: IV) for c in conditions},
            "II_vs_III": defaultdict(lambda: {"statistic": 3, "p": 0.5}), "per_seed": {"trained": per_seed},
            "confusions": {"after_II": []}}


def small_evidence():
    point = {"learning_rate": 0.1, "momentum": 0.9, "figures": defaultdict(lambda: IV),
             "seeds_converged": {"1": 3, "2": 3, "3": 3}, "paired_II_vs_III": {"statistic": 3, "p": 0.5},
             "seeds_with_paper_pattern": {"fig4_paper_pattern": 0, "fig7_paper_pattern": 0}}
    return {"chance_accuracy": 1 / 8, "default_stage_one": "split",
            "presets": {"default_paired": preset("paired"), "default_split": preset("split"), "paper": preset("split")},
            "sensitivity": {"points": [point], "seeds": 3}}


def test_the_counts_are_read_from_the_evaluation():
    n = Counts.of_evaluation(small_evaluation())
    assert (n.targets, n.iterative, n.non_iterative, n.stage_II, n.stage_III, n.trials) == (8, 4, 4, 8, 16, str(TRIALS))
    assert n.examples == {"noun_after_II": "'HEW ROD' seeing AXE", "verb_after_II": "'STIR AXE' seeing AXE",
                          "noun_after_III": "'USE ROD' seeing AXE"}


def test_the_report_prose_states_the_small_lexicons_counts_and_the_papers_only_as_the_papers():
    evd, n = small_evidence(), Counts.of_evaluation(small_evaluation())
    text = "\n".join(evidence_sections(evd, n) + stage_one_section(evd, n) + sensitivity_section(evd, n))
    for own in ("among all 8;", "the 8 stage II commands", "after III: all 16", f"{TRIALS} trials per seed",
                "(DTW, among 8)", "(II: 8 commands, III: 16)", "(of 4)", "closed loop after III (16)",
                "after III (16)", "'HEW ROD' seeing AXE", "'STIR AXE' seeing AXE", "'USE ROD' seeing AXE"):
        assert own in text, own
    for false in ("among all 12", "among 12", "132", "all 24", "12 commands", "(24)", "(of 6)", "HAMMER", "KNIFE"):
        assert false not in text, false
    # the paper's own results may be quoted, but only as the paper's
    for quoted in re.finditer(r"\b(5/6|6/6|12/12)", text):
        assert "paper" in text[max(0, quoted.start() - 40):quoted.start()], text[quoted.start() - 60:quoted.end()]


def write_json(path, data):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def generalisation(data, fold_epochs, full_epochs, held_out):
    split = {"applicable": True, "folds_n": 2,
             "intervals": {"held_out": {"mean": held_out, "ci95": [held_out - 0.1, held_out + 0.1]},
                           "stage_II_only_null": {"mean": 0.25, "ci95": [0.2, 0.3]},
                           "held_out_vision_only": {"mean": 0.3, "ci95": [0.25, 0.35]}},
             "verdict": {"generalises_beyond_null": held_out > 0.3, "language_needed": False}}
    return {"data": data, "config": {"seeds": 4, "max_epochs": full_epochs}, "fold_max_epochs": fold_epochs,
            "full_run": {"intervals": {"accuracy_after_III": {"mean": 0.9, "ci95": [0.85, 0.95]},
                                       "vision_only_after_III": {"mean": 0.4, "ci95": [0.3, 0.5]},
                                       "language_only_after_III": {"mean": 0.1, "ci95": [0.05, 0.15]}}},
            "splits": {"loo": split, "basic_pairs": {"applicable": False, "reason": "no such pair"}}}


def test_the_beyond_the_paper_section_is_made_from_the_generalisation_json(tmp_path):
    assert generalisation_section(tmp_path / "generalisation") == []       # generalise.sh not run: no section
    d = tmp_path / "generalisation"
    write_json(d / "paper" / "generalisation.json", generalisation("data/dataset_v1.json", 7, 70, 0.61))
    write_json(d / "many_to_many" / "generalisation.json",
               generalisation("data/dataset_many_to_many.json", 9, 90, 0.14))
    write_json(d / "stage4" / "stage4.json", {"new_actions": ["TAP"], "intervals": {
        k: {"mean": 0.97, "ci95": [0.925, 1.015]} for k in ("without_rehearsal_new", "with_rehearsal_new",
                                                            "from_scratch_new", "base_old", "without_rehearsal_old",
                                                            "with_rehearsal_old")}})
    write_json(d / "growth" / "growth.json", {"complexity": "O(M^2) per epoch.", "points": [
        {"tools": t, "train_seconds": t / 10, "seed_epochs": 100,
         "accuracy_after_III": {"mean": 1 / t, "ci95": [0, 2 / t]}}
        for t in (5, 10)]})
    text = "\n".join(generalisation_section(d))
    assert text.startswith("## Beyond the paper's lexicon")
    assert "[`generalisation/report.md`](generalisation/report.md)" in text
    assert "Paper lexicon: 4 seeds, held-out folds trained up to 7 epochs per stage, the full run up to 70." in text
    assert ("Many-to-many lexicon: 4 seeds, held-out folds trained up to 9 epochs per stage, the full run up to 90."
            in text)
    assert "held out, loo: 61.0% [51.0%, 71.0%]" in text and "held out, loo: 14.0% [4.0%, 24.0%]" in text
    assert "held out, basic_pairs: not applicable (no such pair)" in text
    assert "- Goal (>= 90.0% on held-out abstract commands, many-to-many lexicon): **not reached**" in text
    assert "stage IV (TAP learned later)" in text and "97.0% [92.5%, 100.0%]" in text    # a share stays <= 100%
    assert "5 tools: 5.00 ms per seed-epoch, accuracy 20.0% [0.0%, 40.0%]" in text and "O(M^2) per epoch." in text


def test_the_many_to_many_lexicon_is_described_from_its_data_set():
    text = lexicon_report.lexicon_description({"data": "data/dataset_many_to_many.json"})
    assert "6 tools for 12 actions, each tool affording one iterative and one non-iterative action" in text
    assert "KNIFE: CHOP, SLICE" in text
    assert "not found" in lexicon_report.lexicon_description({"data": "data/no_such_dataset.json"})
