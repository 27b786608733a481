"""Loading a controller a user names: ``package.module:Class`` or ``path/to/file.py:Class``.

Outside the core, since it imports users' code; the core defines what a controller is
(:class:`multileg_ros.core.controllers.Controller`).
"""

import importlib
import importlib.util
from pathlib import Path

from multileg_ros.core.controllers import Controller

__all__ = ['controller_class', 'load_controller']


def controller_class(spec):
    """The :class:`~multileg_ros.core.controllers.Controller` subclass named by ``spec``:
    ``package.module:Class`` or ``path/to/file.py:Class``.

    Raises
    ------
    ValueError
        Naming what could not be found, in one line.
    """
    module_name, _, class_name = str(spec).rpartition(':')
    if not module_name or not class_name:
        raise ValueError(f'controller {spec!r}: give module:Class or path.py:Class')
    try:
        if module_name.endswith('.py'):
            path = Path(module_name)
            if not path.is_file():
                raise ValueError(f'controller {spec!r}: no file {path}')
            loader_spec = importlib.util.spec_from_file_location(path.stem, path)
            module = importlib.util.module_from_spec(loader_spec)
            loader_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except ValueError:
        raise
    except Exception as error:  # a user's module may fail in any way
        raise ValueError(f'controller {spec!r}: cannot import {module_name}: '
                         f'{type(error).__name__}: {error}') from None
    found = getattr(module, class_name, None)
    if not (isinstance(found, type) and issubclass(found, Controller)):
        raise ValueError(f'controller {spec!r}: {module_name} has no Controller subclass '
                         f'{class_name}')
    return found


def load_controller(spec, n_links, values=None):
    """An instance of the controller named by ``spec`` (see :func:`controller_class`) for
    ``n_links`` links, its parameters ``values`` (``ValueError`` naming a bad one)."""
    return controller_class(spec)(n_links, **(values or {}))
