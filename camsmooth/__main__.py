"""``python -m camsmooth``: the command line (see :mod:`camsmooth.cli`; the one ``__main__``)."""

import sys

from camsmooth.cli.main import main

if __name__ == "__main__":  # worker processes re-import __main__: never start the CLI twice
    sys.exit(main())
