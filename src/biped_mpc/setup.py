from setuptools import find_packages, setup

package_name = "biped_mpc"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="biped-mpc maintainers",
    maintainer_email="maintainers@biped-mpc.dev",
    description="Force-and-moment-based MPC, state estimator and low-level control, with their ROS 2 nodes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "estimator_node = biped_mpc.estimator_node:main",
            "mpc_node = biped_mpc.mpc_node:main",
            "lowlevel_node = biped_mpc.lowlevel_node:main",
            "controller_container = biped_mpc.container:main",
        ],
    },
)
