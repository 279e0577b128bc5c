# How the robot does in each world (docs/worlds.md): every example world x camera mount x v_d,
# each case as `./run.sh experiment` runs it (core fidelity by default: the simulator's closed
# loop without ROS, the same numbers, docs/sweep.md; --fidelity ros: the experiment itself),
# the track metrics of its metrics.csv gathered into one table:
#   ./run.sh python bench/worlds_table.py config/worlds_table.yaml --output results/worlds_table
# A finished case (its metrics.csv) is not run again: rerun the command to resume.
worlds: [paper, oval, scurve, tight_loop, office, warehouse, autorace, two_robots]  # worlds/<name>.yaml
speeds: [0.5, 1.0, 0.3]        # v_d [m/s]
# sim seconds per case: the track window (from the first bend over one lap, or to the open end,
# and 0.5 m on) at v_d, plus start_margin, at most max_duration (a longer window is measured in
# part: "lap / tape done" no)
start_margin: 5.0              # [s] from rest onto the tape
max_duration: 90.0             # [s]
line_duration: 20.0            # [s] on a straight line (the paper world)
# a mount: the parameter file, cases file and case for a straight line (line) and for curved
# tape (curve); params_file '' = the world's own params_file (config/track.yaml for curves);
# world: false = the paper's line without the world file (the same tape and floor, the
# parameter file's start: the paper world's start, 1.4 m from the line and facing away from
# it, is out of a forward camera's view, which sees the floor 0.17-0.63 m ahead)
mounts:
  downward:
    line: {params_file: "", cases_file: "", case: adaptive}
    curve: {params_file: "", cases_file: "", case: adaptive_ff}
  tilted:
    line: {params_file: tilted.yaml, cases_file: "", case: adaptive, world: false}
    curve: {params_file: tilted_curves.yaml, cases_file: "", case: adaptive}  # no feed-forward
  tilted_floor:                # the same mount with detector_pipeline: floor (curves only: no
    line: null                 # parameter file has it on the paper's line; null = not run)
    curve: {params_file: tilted_track.yaml, cases_file: tilted_track_cases.yaml,
            case: adaptive_ff}
