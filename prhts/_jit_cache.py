"""Keep numba's on-disk cache of prhts functions in step with all of prhts' sources.

numba validates a cached function against its own source file only.  A cached function
of ``monolithic.py`` embeds the equations of ``gear_train.py`` and the others, so an
edit there (or an upgrade of prhts) would silently keep running the old compiled
equations.  Every prhts function cached with ``cache=True`` gets a source stamp that
also covers a hash of every module of the package; any change recompiles.  Functions
of other packages keep numba's own behaviour.  Imported first by ``prhts/__init__.py``,
before any function is decorated.
"""

import hashlib
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def sources_digest() -> str:
    """Hash of every Python source of the prhts package."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _install() -> None:
    try:
        from numba.core import caching
    except ImportError:  # no numba: nothing is cached
        return
    digest = sources_digest()

    def stamped(base):
        class Locator(base):
            def get_source_stamp(self):
                return (super().get_source_stamp(), digest)

            @classmethod
            def from_function(cls, py_func, py_file):
                module = getattr(py_func, "__module__", "") or ""
                if module != "prhts" and not module.startswith("prhts."):
                    return None
                return super().from_function(py_func, py_file)

        Locator.__name__ = f"Prhts{base.__name__}"
        return Locator

    try:
        impl = caching.CacheImpl
        ours = [
            stamped(c)
            for c in (
                caching.UserProvidedCacheLocator,  # NUMBA_CACHE_DIR, if set
                caching.InTreeCacheLocator,
                caching.UserWideCacheLocator,
            )
        ]
        if not any(c.__name__.startswith("Prhts") for c in impl._locator_classes):
            impl._locator_classes = ours + list(impl._locator_classes)
    except AttributeError:  # numba's internals moved: keep its default behaviour
        pass


_install()
