"""Time and peak memory of build_model and compile_controller for each gallery URDF robot.

Each robot in its own process (clean peak RSS): ``python benchmarks/gallery_scale.py [name ...]``
prints one Markdown row per robot (names: six_axis, seven_axis, mobile_manipulator).
"""
import resource
import subprocess
import sys
import tempfile
import time

ROBOTS = {"six_axis": "six_axis_scenario", "seven_axis": "seven_axis_scenario",
          "mobile_manipulator": "mobile_manipulator_scenario"}


def measure(name: str) -> str:
    import mm_casadi as mm
    from mm_casadi import gallery, model

    timings = {}
    original = model.build_model

    def timed_build(*args, **kwargs):
        start = time.perf_counter()
        robot = original(*args, **kwargs)
        timings["build_model"] = time.perf_counter() - start
        timings["rss_build"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        return robot

    gallery.build_model = timed_build          # the arm-on-unicycle robots
    mm.urdf_robot.build_model = timed_build    # the whole robot
    start = time.perf_counter()
    scenario = getattr(gallery, ROBOTS[name])()
    timings["scenario"] = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as build_dir:
        start = time.perf_counter()
        mm.compile_controller(scenario.controller, scenario.trajectory, build_dir=build_dir)
        timings["compile"] = time.perf_counter() - start
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    robot = scenario.robot
    return (f"| {name} | {robot.nq} | {robot.nz} | {timings['build_model']:.1f} s | {timings['rss_build']:.0f} MB | "
            f"{timings['scenario'] - timings['build_model']:.1f} s | {timings['compile']:.1f} s | {rss:.0f} MB | "
            f"{children:.0f} MB |")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--one":
        print(measure(sys.argv[2]), flush=True)
        sys.exit(0)
    print("| robot | nq | nz | build_model | peak RSS after build | outputs + law | compile_controller | "
          "peak RSS | peak RSS of the compiler |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in sys.argv[1:] or ROBOTS:
        subprocess.run([sys.executable, __file__, "--one", name], check=True)
