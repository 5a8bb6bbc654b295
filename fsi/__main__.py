"""`python -m fsi ...`: the command line (fsi.cli), as `fsi ...`."""
import sys

from fsi.cli import main

sys.exit(main())
