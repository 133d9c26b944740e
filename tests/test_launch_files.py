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


def test_the_robots_launch_file_rehearses_on_the_simulated_robot_and_starts_rviz_and_the_xtion_on_request():
    robot = roslaunch("--nodes", "spm", "explore_place.launch").split()
    assert "/sim_camera" not in robot and "/rviz" not in robot and "/place_mission" in robot
    sim = roslaunch("--nodes", "spm", "explore_place.launch", "sim:=true", "rviz:=true").split()
    assert set(robot) - {"/arduino_bridge"} <= set(sim)  # the same nodes (the simavr head's bridge among them)
    assert "/sim_camera" in sim and "/rviz" in sim
    params = yaml.safe_load(roslaunch("--dump-params", "spm", "explore_place.launch", "sim:=true", "scene:=lounge"))
    assert params["/sim_camera/scene"] == "lounge" and params["/sim_camera/move_on_mission_next"] is True
    assert params["/sim_camera/publish_ground_truth"] is False  # the robot has none
    assert params["/place_mission/database"] == params["/spm/database"]  # the mission is stored beside the place
    # camera:=openni2 includes the Xtion's driver; where it is not installed, roslaunch says so
    cmd = f"source {ROOT}/devel/setup.bash && roslaunch --nodes spm explore_place.launch camera:=openni2"
    out = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=60)
    installed = subprocess.run(["bash", "-c", f"source {ROOT}/devel/setup.bash && rospack find openni2_launch"])
    if installed.returncode == 0:
        assert out.returncode == 0 and "/place_mission" in out.stdout
    else:
        assert out.returncode != 0 and "openni2_launch" in out.stdout + out.stderr
    for launch in (("apes_eval", "replay.launch", "bag:=x.bag"), ("apes_eval", "demo.launch")):
        assert "/rviz" in roslaunch("--nodes", *launch, "rviz:=true").split()
