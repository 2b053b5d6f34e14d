"""``python -m lmict``: the command line (:mod:`lmict.cli`)."""

from lmict.cli import main

raise SystemExit(main())
