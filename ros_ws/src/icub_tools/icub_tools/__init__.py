"""The project's tools on top of the graph harness (icub_graph): the demo, the soak and the
benchmarks. Nothing of the graph imports them.
    demo             commands carried out live, with pictures (scripts/demo.sh)
    soak             many random commands against the supervised graph (scripts/soak.sh)
    graph_bench      command -> first set-point and the network's step (scripts/bench_graph.sh)
    viewer_bench     what the viewer costs the graph, on against off (bench_graph.sh --viewer),
                     with bench_stats, bench_pool (several runs as one) and stand_ins
    perception_bench the detector's accuracy and speed, the tracker's settling time
                     (scripts/bench_perception.sh), in closed_loop's simulated time
"""
