"""The wheel also carries telescale-gym.pth at the top of site-packages (src/_telescale_gym.py
says why); everything else is in pyproject.toml."""

import os

from setuptools import setup
from setuptools.command.build_py import build_py

PTH = "telescale-gym.pth"


class BuildPyWithPth(build_py):
    """build_py, plus the .pth file beside the packages."""

    def run(self):
        super().run()
        self.copy_file(os.path.join("src", PTH), os.path.join(self.build_lib, PTH))

    def get_outputs(self, include_bytecode=1):
        return [*super().get_outputs(include_bytecode), os.path.join(self.build_lib, PTH)]


setup(cmdclass={"build_py": BuildPyWithPth})
