from setuptools import find_packages, setup

package_name = "biped_ros"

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
    description="The shell layer every node uses: spin loop, QoS, publishers, parameters, diagnostics.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
