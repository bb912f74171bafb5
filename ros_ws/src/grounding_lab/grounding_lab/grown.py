"""Many-to-many lexicons grown to more tools from the recorded data set.

    grown(dataset_many_to_many, n_tools) -> a data set dict with n_tools tools

The 12 recorded actions stay as they are: every sequence's joints are one of the 12 recordings of
`data/dataset_many_to_many.json` (no synthetic trajectory). Each new tool affords one iterative
and one non-iterative of those actions (a different pair for every tool while pairs last, then
again in order) and looks unlike every other tool (a size, colour and shape no other tool has; its
features are the perception's encoding of them, icub_sim.features.encode_features). The commands
follow the data set's stages: stage I one sequence per new tool (its iterative action, seen with
it), stage II both basic commands, stage III both abstract commands, with the abstract word of
each action as the lexicon gives it.

The lexicon file gives each action one tool, so a tool cannot afford an existing action there;
the grown lexicon says which tools afford which action in `affords` ({tool: [actions]}), and the
evaluation reads a tool's actions from the commands (compose.Scorer). The new tools exist only
offline: they have no parts, so the simulator cannot place them.
"""
import copy
import itertools

import numpy as np

from icub_sim.features import encode_features
from icub_sim.lexicon import lexicon_digest


def affordance_pairs(actions):
    """(iterative, non-iterative) pairs in a fixed order: the recorded lexicon's own pairs first
    (one per tool), then every other combination, shifted so consecutive tools differ in both."""
    it = [a["name"] for a in actions if a["iterative"]]
    non = [a["name"] for a in actions if not a["iterative"]]
    pairs = []
    for shift in range(len(non)):
        pairs += [(it[i], non[(i + shift) % len(non)]) for i in range(len(it))]
    return pairs


def grown(dataset, n_tools):
    lex = dataset["lexicon"]
    tools = list(lex["tools"])
    if n_tools < len(tools):
        raise ValueError(f"a grown lexicon has at least the data set's {len(tools)} tools, not {n_tools}")
    acts = lex["actions"]
    by_name = {a["name"]: a for a in acts}
    taken = {(t["size"], t["colour"], t["shape"]) for t in tools}
    looks = [c for c in itertools.product(("small", "big"), lex["colours"], lex["shapes"]) if c not in taken]
    pairs = affordance_pairs(acts)
    if n_tools - len(tools) > len(looks):
        raise ValueError(f"only {len(looks)} more tools can look unlike the others")
    out = copy.deepcopy(dataset)
    seqs = out["sequences"]
    rec = {s["action"]: s for s in dataset["sequences"] if s["stage"] == 2}
    first = {s["action"]: s for s in dataset["sequences"] if s["stage"] == 1}
    affords = {}
    for a in acts:
        affords.setdefault(a["tool"], []).append(a["name"])
    new_tools = []
    for k in range(n_tools - len(tools)):
        size, colour, shape = looks[(k * 7) % len(looks)] if len(looks) > 7 else looks[k]
        while (size, colour, shape) in taken:          # (k * 7) mod len can revisit: take the next free look
            size, colour, shape = looks[(looks.index((size, colour, shape)) + 1) % len(looks)]
        taken.add((size, colour, shape))
        name = f"TOOL{k + 1:02d}"
        pair = pairs[(len(tools) + k) % len(pairs)]
        new_tools.append({"name": name, "size": size, "colour": colour, "shape": shape, "parts": []})
        affords[name] = list(pair)
        out["features"][name] = encode_features(size == "big", lex["colours"][colour]["code"],
                                                lex["shapes"].index(shape)).tolist()
        seqs.append(dict(first[pair[0]], tool=name, features=out["features"][name]))
        for action in pair:
            for stage, word in ((2, action), (3, by_name[action]["abstract"])):
                seqs.append(dict(rec[action], stage=stage, action_word=word, object_word=name, tool=name,
                                 features=out["features"][name]))
    out["lexicon"] = dict(copy.deepcopy(lex), tools=tools + new_tools, affords=affords,
                          description=f"{lex.get('description', '')} Grown to {n_tools} tools (grounding_lab.grown).")
    out["object_words"] = [t["name"] for t in out["lexicon"]["tools"]]
    out["lexicon_sha256"] = lexicon_digest(out["lexicon"])
    out["sequences"] = sorted(seqs, key=lambda s: s["stage"])
    out["grown_from"] = {"lexicon_sha256": dataset["lexicon_sha256"], "tools": n_tools}
    return out


def check(dataset):
    """Every grown tool's look is unique and every tool affords one iterative and one non-iterative action."""
    looks = [(t["size"], t["colour"], t["shape"]) for t in dataset["lexicon"]["tools"]]
    assert len(set(looks)) == len(looks)
    it = {a["name"]: a["iterative"] for a in dataset["lexicon"]["actions"]}
    for tool, acts in dataset["lexicon"]["affords"].items():
        assert sorted(it[a] for a in acts) == [False, True], (tool, acts)
    feats = np.array(list(dataset["features"].values()))
    assert len({tuple(f) for f in feats}) == len(feats)
