import sys

from fem_vs_lattice.cli import main

sys.exit(main())
