"""`python -m clrender.cli`: the same as the `clrender` console script."""
import sys

from clrender.cli.main import main

sys.exit(main())
