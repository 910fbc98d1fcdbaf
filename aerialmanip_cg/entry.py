"""The console script `aerialmanip-cg`: a Ctrl-C while the command line itself is imported exits
130 with one line, as one anywhere after it does (cli.main). This module imports nothing heavy, so
the window before it can take the interrupt is the interpreter's own start."""

import sys


def main() -> int:
    # The call is inside the try too: a Ctrl-C between the import and cli.main's own handling of
    # it (a few bytecodes) is answered the same way.
    try:
        from aerialmanip_cg.cli import main as command_line

        return command_line()
    except KeyboardInterrupt:
        print("aerialmanip-cg: interrupted", file=sys.stderr)
        return 130  # cli.EXIT_INTERRUPTED, which cannot be imported here
