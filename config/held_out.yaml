# The many-to-many lexicon's model with one abstract command never heard:
# models/held_out.pt, the `transfer` family with a 40-unit generator (`transfer_h40`, docs/models.md:
# the best held-out model on this lexicon) trained on data/dataset_many_to_many.json without
# "USE KNIFE" (grounding_train --model transfer --model-config '{"hidden": 40}' --hold-out "USE KNIFE"
# --seeds 10: its best.pt; its checkpoint's extra.held_out names the command). Layered on config/graph.yaml:
#   scripts/run_graph.sh --model config/held_out.yaml
#   scripts/demo.sh --model config/held_out.yaml "USE KNIFE" KNIFE
# tests/lexicon/test_held_out_live.py sends that command to the live graph and checks the executed
# action against the offline evaluation of the same checkpoint.
/**/icub_bridge:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json

/**/object_detector:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json

/**/grounding_net:
  ros__parameters:
    checkpoint: models/held_out.pt
    dataset: data/dataset_many_to_many.json

/**/icub_viewer:
  ros__parameters:
    lexicon_path: data/lexicon_many_to_many.json
    dataset: data/dataset_many_to_many.json
