"""`python -m arborist` is the `arborist` command."""

import sys

from arborist.cli import main

sys.exit(main())
