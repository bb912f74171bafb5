# The many-to-many model (results/generalisation/report.md): data/lexicon_many_to_many.json,
# 6 tools each affording one iterative and one non-iterative action, so "USE KNIFE" (CHOP) and
# "MAKE KNIFE" (SLICE) differ only in the word. Layered on config/graph.yaml:
#   scripts/run_graph.sh --model config/many_to_many.yaml
#   scripts/demo.sh --model config/many_to_many.yaml "MAKE KNIFE" KNIFE
# Paths are relative to the repository root (the scripts run there). Every node that reads the
# lexicon or the data set gets this model's: the bridge (the tools it can place), the detector
# (the tools it recognises and their features), the network, and the viewer that
# scripts/demo.sh --view starts with this file alone (its tool picker, the trained trajectory
# it draws). tests/ros_layer/test_graph_config.py checks each key against its node.
/**/icub_bridge:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json

/**/object_detector:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json

/**/grounding_net:
  ros__parameters:
    checkpoint: models/many_to_many.pt
    dataset: data/dataset_many_to_many.json

/**/icub_viewer:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json
    dataset: data/dataset_many_to_many.json
