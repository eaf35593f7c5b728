"""falter-gym: depth-camera quadrocopter navigation indoors (Gymnasium + pybullet), after FALTER."""

from pathlib import Path

from setuptools import find_packages, setup

here = Path(__file__).parent
config_files = [str(p.relative_to(here / "configs")) for p in (here / "configs").rglob("*.yaml")]

setup(
    name="falter-gym",
    version="0.1.0",
    description="Gymnasium environment and baselines for depth-camera quadrocopter navigation (FALTER thesis)",
    long_description=(here / "README.md").read_text(encoding="utf-8") if (here / "README.md").exists() else "",
    long_description_content_type="text/markdown",
    python_requires=">=3.10",
    packages=[*find_packages(include=["falter_gym", "falter_gym.*"]), "falter_gym.configs"],
    package_dir={"falter_gym.configs": "configs"},
    package_data={"falter_gym.configs": config_files},
    include_package_data=True,
    install_requires=[
        "gymnasium>=1.0,<2",
        "pybullet>=3.2.5",
        "numpy>=1.24",
        # OpenCV 4.x: 5.x dropped CascadeClassifier, which the perception comparison needs.
        "opencv-python-headless>=4.8,<5",
        "stable-baselines3>=2.3,<3",
        # RecurrentPPO: the LSTM policy that falter imitate fits with policy.lstm_hidden.
        "sb3-contrib>=2.3,<3",
        # A range: CI installs the small CPU build (torch==2.13.0) first; pip keeps it.
        "torch>=2.1,<3",
        "pyyaml>=6",
        # The exact ray-cast depth backend compiles with numba (cache=True): 10x faster than numpy.
        "numba>=0.60",
        # falter train / compare: SB3's TensorBoard logging and progress bar, matplotlib report plots.
        "tensorboard>=2.14",
        "tqdm>=4.60",
        "rich>=13",
        "matplotlib>=3.7",
    ],
    extras_require={
        "dev": ["pytest>=8", "ruff>=0.6", "scipy>=1.10"],  # scipy: Dijkstra reference in the A* tests
    },
    entry_points={"console_scripts": ["falter=falter_gym.cli:main"]},
    classifiers=[
        "Programming Language :: Python :: 3",
        "Topic :: Scientific/Engineering :: Artificial Intelligence",
    ],
)
