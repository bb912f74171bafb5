# The many-to-many model (issue 10, results/generalisation/report.md): data/lexicon_many_to_many.json,
# 6 tools each affording one iterative and one non-iterative action, so "USE KNIFE" (CHOP) and
# "MAKE KNIFE" (SLICE) differ only in the word. Layered on config/graph.yaml:
#   scripts/run_graph.sh --model config/many_to_many.yaml
#   scripts/demo.sh --model config/many_to_many.yaml "MAKE KNIFE" KNIFE
# Paths are relative to the repository root (the scripts run there).
/**/icub_bridge:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json

/**/grounding_net:
  ros__parameters:
    checkpoint: models/many_to_many.pt
    dataset: data/dataset_many_to_many.json
