from pathlib import Path

from setuptools import find_packages, setup

package_name = "biped_bringup"
here = Path(__file__).resolve().parent

# config/ and scenarios/ sit at the package root (where users pass them with --params-file). They are
# installed twice: into share/biped_bringup/ (the ROS convention) and as package data
# biped_bringup/config/*.yaml, biped_bringup/scenarios/*.yaml, so ROS-free core code finds them with
# importlib.resources.files("biped_bringup") / "config" / "sim_node.yaml".
data_dirs = [d for d in ("config", "scenarios") if (here / d).is_dir()]


def rel_glob(pattern: str) -> list[str]:
    """Files matching `pattern` below this package, as paths relative to setup.py (what data_files wants)."""
    return sorted(str(p.relative_to(here)) for p in here.glob(pattern))


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]) + [f"{package_name}.{d}" for d in data_dirs],
    package_dir={f"{package_name}.{d}": d for d in data_dirs},
    package_data={f"{package_name}.{d}": ["*.yaml"] for d in data_dirs},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", rel_glob("launch/*.launch.py")),
    ]
    + [(f"share/{package_name}/{d}", rel_glob(f"{d}/*.yaml")) for d in data_dirs],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="biped-mpc maintainers",
    maintainer_email="maintainers@biped-mpc.dev",
    description="Parameters, scenarios, launcher, recorder node, metrics, plots and the biped command.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node = biped_bringup.recorder_node:main",
            "sim_container = biped_bringup.sim_container:main",
            "bench_probe_node = biped_bringup.bench_probe_node:main",
            "cmd_latency_node = biped_bringup.cmd_latency_node:main",
            "relay_node = biped_bringup.relay_node:main",
            "foxglove_node = biped_bringup.foxglove_node:main",
            "teleop_node = biped_bringup.teleop_node:main",
            "biped = biped_bringup.cli:main",
        ],
    },
)
