"""What produced an output: package versions for the metadata of every EXR and baseline."""

from __future__ import annotations


def package_versions(packages=("numpy",)) -> dict[str, str]:
    """Python's and ocean-ref's versions plus those of ``packages`` ("not installed" where absent)."""
    import platform
    from importlib import metadata

    out = {"python": platform.python_version()}
    for p in ("ocean-ref", *packages):
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out
