"""grounding_evaluate on a tiny run, and the quick reproduce script CI runs."""
import json
import math

from grounding_lab.evaluate import evaluate


def test_report_on_tiny_run(tiny_run):
    out, _ = tiny_run
    r = evaluate(out)
    report = (out / "report.md").read_text()
    for heading in ("Convergence", "Sensorimotor mapping", "Word outputs", "Incompatible conditions", "Fig. 9"):
        assert heading in report
    for fig in ("fig4_dtw_after_II.png", "fig5_noun_after_II.png", "fig6_verb_after_II.png", "fig7_dtw_after_III.png",
                "fig8_noun_after_III.png", "fig9_pca_II_vs_III.png", "convergence.png"):
        assert (out / fig).stat().st_size > 5000, fig
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["incompatible"]["noun_after_II"]["trials_per_seed"] == 132
    assert len(ev["accuracy"]["after_III"]["closed_loop"]["per_seed_both"]) == 3
    assert ev["fig5"]["linkage"] == "average" and len(ev["fig5"]["observations"]) == 7
    assert 0 < ev["fig9"]["explained_variance_3pc_total"] <= 1
    gray = ev["fig4"]["iterative"]
    assert len(gray["mean"]) == 6 and len(gray["mean"][0]) == 6
    # The trained tiny run already gets most commands right closed loop.
    assert r["accuracy"]["after_III"]["closed_loop"]["among_all"] > 0.5


def claims(share=0.5, native_mean=0.9899, verdict="agrees", native_verdict="agrees", fragile=False):
    return {"claims": [{"share": share, "perturbed": {"native": {"mean": native_mean, "verdict": native_verdict}},
                        "verdict": verdict, "fragile": fragile}]}


def test_verify_holds_portable_figures_to_the_number_and_leaves_the_native_builds_out():
    """The native build sums in another order on each CPU: its figures and the verdicts they
    decide move; the portable build's figures may not move by one bit, and no other verdict or
    fragile flag may change."""
    from grounding_lab.verify import compare
    got = compare(claims(), claims(native_mean=0.5, native_verdict="not shown"), exact=True)
    assert got["differ"] == [] and got["verdicts_differ"] == [] and got["figures"] == 1
    assert got["native"] == 1 and got["native_verdicts"] == 1 and got["native_verdicts_equal"] == 0
    assert got["verdicts"] == 1
    assert [d[0] for d in compare(claims(), claims(fragile=True), exact=True)["differ"]] == ["claims/0/fragile"]
    one_bit = compare(claims(), claims(share=math.nextafter(0.5, 1)), exact=True)
    assert [d[0] for d in one_bit["differ"]] == ["claims/0/share"]
    assert len(compare(claims(), claims(verdict="not shown"), exact=True)["verdicts_differ"]) == 1
