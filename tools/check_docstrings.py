"""Validate the numpydoc form of every public docstring of promp.

Public means: every name in ``promp.__all__`` and in the ``__all__`` of the public subpackages
(``promp.sim``, ``promp.datasets``, ``promp.io``), and every public method and property of the
public classes. Each is checked with ``numpydoc.validate.validate``; the checks listed in
``IGNORED`` are left out (they ask for sections that not every callable needs).

Usage::

    python tools/check_docstrings.py            # report, exit 1 on any error
    python tools/check_docstrings.py ProMP.fit  # only the names that contain this text
"""

from __future__ import annotations

import importlib
import inspect
import sys

from numpydoc.validate import validate

# SA01: no "See Also"; EX01: no "Examples" (methods are exampled at class or module level);
# ES01: no extended summary; GL08: private helpers reached through public classes (dataclass
# machinery); RT02: the first line of Returns names a type, which we do; PR02: numpydoc
# misreads keyword-only dataclass fields; SS05: "Returns ..." is fine as a summary verb.
IGNORED = {"SA01", "EX01", "ES01", "GL08", "RT02", "SS05", "PR02"}

PACKAGES = ["promp", "promp.sim", "promp.datasets", "promp.io"]


def _public_names() -> list[str]:
    names: list[str] = []
    for pkg_name in PACKAGES:
        try:
            pkg = importlib.import_module(pkg_name)
        except ImportError:
            continue
        for name in getattr(pkg, "__all__", []):
            if name.startswith("__"):
                continue
            obj = getattr(pkg, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            qual = f"{obj.__module__}.{obj.__qualname__}"
            names.append(qual)
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, (classmethod, staticmethod)):
                        member = member.__func__
                    if inspect.isfunction(member) or isinstance(member, property):
                        names.append(f"{qual}.{attr}")
    return sorted(set(names))


def main(argv: list[str]) -> int:
    """Print every docstring error of the public names and return 1 if there is any.

    Parameters
    ----------
    argv : list of str
        Optional filters: only names containing one of these strings are checked.

    Returns
    -------
    int
        0 when every checked docstring passes, else 1.
    """
    names = _public_names()
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    n_bad = 0
    for name in names:
        try:
            result = validate(name)
        except Exception as exc:  # numpydoc cannot import or parse it
            print(f"{name}: cannot validate ({exc})")
            n_bad += 1
            continue
        errors = [(c, m) for c, m in result["errors"] if c not in IGNORED]
        if errors:
            n_bad += 1
            for code, msg in errors:
                print(f"{name}: {code} {msg}")
    print(f"{len(names) - n_bad} of {len(names)} public docstrings pass")
    return 1 if n_bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
