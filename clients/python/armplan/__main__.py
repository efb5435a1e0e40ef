"""`python3 -m armplan ...` is armctl."""
import sys

from armplan.cli import main

sys.exit(main())
