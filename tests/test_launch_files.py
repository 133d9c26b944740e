"""roslaunch resolves the mission launch files (the demo, `roslaunch apes_eval demo.launch scene:=S`, and the robot's
`roslaunch spm explore_place.launch`) to the nodes and parameters they promise."""

import subprocess
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def roslaunch(*args: str) -> str:
    cmd = f"source {ROOT}/devel/setup.bash && roslaunch {' '.join(args)}"
    proc = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def test_the_demo_launch_runs_the_whole_mission():
    nodes = roslaunch("--nodes", "apes_eval", "demo.launch").split()
    for node in ("/sim_camera", "/discovery", "/exploration", "/recognizer", "/spm", "/demo_mission"):
        assert node in nodes
    assert "/record" not in nodes  # record:=true records (./apes demo passes it)
    assert "/record" in roslaunch("--nodes", "apes_eval", "demo.launch", "record:=true").split()
    # Both record with the one recorder and its one topic list (spm/config/recorded_topics.yaml), the depth image
    # the discovery node cut with unless record_depth:=false.
    for pkg, launch in (("apes_eval", "demo.launch"), ("spm", "explore_place.launch")):
        program = Path(roslaunch("--args", "/record", pkg, launch, "record:=true").split()[0])
        assert program.name == "record_mission" and "spm" in program.parts  # the source's or the devel space's
        params = yaml.safe_load(roslaunch("--dump-params", pkg, launch, "record:=true"))
        assert params["/record/depth"] is True
        params = yaml.safe_load(roslaunch("--dump-params", pkg, launch, "record:=true", "record_depth:=false"))
        assert params["/record/depth"] is False
    params = yaml.safe_load(roslaunch("--dump-params", "apes_eval", "demo.launch", "scene:=lounge"))
    assert params["/demo_mission/scene"] == "lounge" and params["/sim_camera/scene"] == "lounge"
    assert params["/demo_mission/base_points"] == []  # every base point of the scene
    params = yaml.safe_load(roslaunch("--dump-params", "apes_eval", "demo.launch", "base_points:=[1,0]"))
    assert params["/demo_mission/base_points"] == [1, 0]
