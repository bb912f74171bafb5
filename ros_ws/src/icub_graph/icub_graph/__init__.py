"""The graph harness: start, supervise and stop the graph; the one client that talks to it.

Everything that runs the graph as a whole uses it: scripts/run_graph.sh (a thin wrapper over
icub_graph.run), say.sh and place.sh (icub_graph.user), the demo, the soak, the benchmarks
(icub_tools) and the graph tests. No node imports it.
    launch      each node's command line: the params files, the step period and the arm's move
    timing      the arm-move rule (the step period's home is the network's runner)
    supervisor  the node processes: started, restarted after a death, stopped by their PIDs
    model       which model and data set the graph runs (a model's params file, read as YAML)
    settle      the one rule for "the detector has settled on the placed tool" (pure)
    client      the one client: place and settle, say, wait for a status
"""
