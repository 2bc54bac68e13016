"""The launcher: runs a scenario as one process per node, prefixes their log lines, records the run, writes a summary.

    python3 scripts/bringup.py [--config config/paper.yaml] [--duration S] [--realtime] [--no-record] ...
    python3 scripts/bringup.py --in-process [--config F] [--delay ...] [--loss ...] ...

The scenario file is an ordinary ROS 2 params file, checked against the graph before any node starts
(hawkeye_tools.scenario_check); its `/bringup` section (ignored by the nodes) says which perception to run (`camera`
or `ideal`) and the headline band. `plan` says what the run starts: each node as `python -m <module> --ros-args
--params-file <scenario> --params-file <the launcher's> -r __node:=<name> ...`, stages grouped by `--container` into
one process (hawkeye_common.stage_container, like a ROS component container), `--prefix NODES=COMMAND` put before a
node's command (a launch file's `prefix`: `ip netns exec uav` puts it on another host, hawkeye_tools.hosts); the
parameters the launcher gives the nodes are written beside the summary (`<summary>.params.yaml`) and named in the
output. `supervisor` starts and watches the processes (respawn, signals). `--in-process` runs the same stages in
this one process instead (hawkeye_tools.in_process), in lockstep and without DDS with the graph's results, or with
`--delay` and `--loss` in virtual real time over links that delay and lose messages (hawkeye_tools.links). The
summary (hawkeye_eval.summary) is the same for both. Exit status: 0 on a complete run, 1 if a node failed, 2 on a
bad scenario file or command line, 130 when interrupted.
"""
