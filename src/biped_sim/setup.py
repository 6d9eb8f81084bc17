from pathlib import Path

from setuptools import find_packages, setup

package_name = "biped_sim"
here = Path(__file__).resolve().parent


def rel_glob(pattern: str) -> list[str]:
    """Files matching `pattern` below this package, as paths relative to setup.py (what data_files wants)."""
    return sorted(str(p.relative_to(here)) for p in here.glob(pattern))


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    # the MJCF files are package data, found by the core via importlib.resources
    package_data={package_name: ["models/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/models", rel_glob("biped_sim/models/*.xml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="biped-mpc maintainers",
    maintainer_email="maintainers@biped-mpc.dev",
    description="MuJoCo simulator of the 10-DoF biped and its ROS 2 node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = biped_sim.sim_node:main",
        ],
    },
)
