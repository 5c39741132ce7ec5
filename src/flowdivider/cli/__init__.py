"""The ``flowdivider`` command line: :mod:`.main` builds the parser and dispatches; one
module per subcommand (``cli/<name>.py``) registers its options and turns parsed
arguments into a call of the library (it computes nothing itself)."""

from flowdivider.cli.main import main

__all__ = ["main"]
