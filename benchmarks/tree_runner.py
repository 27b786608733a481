"""Run a module of another checkout of this package, for rows side by side with the code
before a change (``benchmark.py --compare-with TREE``, ``TREE`` a ``git worktree`` of the
older commit):

    python tree_runner.py TREE MODULE [ARGS ...]

The checkout's package is imported instead of the installed one (an editable install's
finder is left out); everything else is this environment's.
"""

import runpy
import sys


def main():
    tree, module, *arguments = sys.argv[1:]
    sys.meta_path[:] = [finder for finder in sys.meta_path
                        if 'editable' not in getattr(finder, '__module__', '')
                        and 'editable' not in type(finder).__module__]
    sys.path.insert(0, tree)
    sys.argv = [module] + arguments
    runpy.run_module(module, run_name='__main__', alter_sys=True)


if __name__ == '__main__':
    main()
