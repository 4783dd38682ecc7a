"""ament_python package: taxi_planner (also installable with pip)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "taxi_planner"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "benchmarks"]),
    python_requires=">=3.10",
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    install_requires=[
        "numpy",
        "scipy",
        "clarabel",
        "pyyaml",
        "matplotlib",
    ],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        "test": ["pytest", "pytest-xdist", "hypothesis", "toppra", "casadi", "cvxpy", "mutmut",
                 "ruff", "import-linter", "mypy"],
        "batch": ["ray", "pyarrow"],
        "fast": ["numba"],  # compiled scalar recurrences (the sideslip design, eq. (13))
    },
    zip_safe=True,
    maintainer="taxi_planner developers",
    maintainer_email="dev@taxi-planner.invalid",
    description="Convex optimal speed and actuator planning for electric aircraft taxiing.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "taxi-plan = taxi_planner.apps.cli:main",
            "taxi-demo = taxi_planner.ros.demo:main",
            "planner = taxi_planner.ros.runner:planner",
            "mock_aircraft = taxi_planner.ros.runner:mock_aircraft",
            "route_publisher = taxi_planner.ros.runner:route_publisher",
        ],
    },
)
