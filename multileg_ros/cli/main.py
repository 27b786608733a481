"""The ``multileg`` command: the parser of all sub-commands and the entry point.

Every sub-command reports a bad argument or input as one line on stderr and exits 2.
"""

import signal
import sys

from multileg_ros.cli import analyze, demo, interfaces, offline, pictures, run, studies
from multileg_ros.cli.common import Parser, PROGRAM, UsageError

SUBCOMMAND_MODULES = (offline, run, analyze, pictures, demo, studies, interfaces)


def build_parser():
    parser = Parser(prog=PROGRAM, description='Simulate and analyse the springy multi-link '
                                              'body of multi-legged walkers.')
    commands = parser.add_subparsers(dest='command', required=True, parser_class=Parser)
    for module in SUBCOMMAND_MODULES:
        module.register(commands)
    return parser


def main(argv=None):
    parser = build_parser()
    # A supervisor's SIGTERM ends a command as Ctrl-C does: the nodes it started are stopped.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        args = parser.parse_args(argv)
        return args.handler(args)
    except UsageError as error:
        print(f'{PROGRAM}: error: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROGRAM}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
