"""Package layout: behaviours/ and plugins/ install as arborist.behaviours and arborist.plugins.

The package list is derived from the folders, so a new subpackage needs no edit here.
The firmware simulator (firmware/sim, Rust + PyO3) builds as arborist._firmware, always in
release mode because the simulator's speed targets depend on it.
"""

from setuptools import find_packages, setup
from setuptools_rust import Binding, RustExtension

PACKAGE_DIRS = {
    "arborist": "arborist",
    "arborist.behaviours": "behaviours",
    "arborist.plugins": "plugins",
}


def _packages() -> list[str]:
    found = []
    for package, folder in PACKAGE_DIRS.items():
        found.append(package)
        found.extend(f"{package}.{sub}" for sub in find_packages(folder))
    return [*found, "arborist.data"]  # robot descriptions: a data-only folder


setup(
    packages=_packages(),
    package_dir=PACKAGE_DIRS,
    include_package_data=True,
    package_data={"arborist.data": ["*.yaml"], "arborist.drivers": ["protocol.yaml"]},
    rust_extensions=[
        RustExtension(
            "arborist._firmware",
            path="firmware/sim/Cargo.toml",
            binding=Binding.PyO3,
            debug=False,
        )
    ],
    zip_safe=False,
)
