"""The one build step pyproject.toml cannot say: the viewer's demo pair ships in the wheel.

``resources/`` stays the top-level folder of the source tree (``make demo`` regenerates it);
building a wheel copies the files the viewer reads at run time into the package ``app`` as
``app/resources/``, where :func:`app.script._resources` finds them through
``importlib.resources``. An editable install (``pip install -e``) copies nothing: the viewer then
reads ``resources/`` in the source tree.
"""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: What the viewer and the command line read at run time from resources/.
RUNTIME_RESOURCES = ("demo_a.ply", "demo_b.ply", "README.md")


class BuildWithResources(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        source = Path(__file__).resolve().parent / "resources"
        target = Path(self.build_lib) / "app" / "resources"
        target.mkdir(parents=True, exist_ok=True)
        for name in RUNTIME_RESOURCES:
            shutil.copy2(source / name, target / name)


setup(cmdclass={"build_py": BuildWithResources})
