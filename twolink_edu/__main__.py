"""``python -m twolink_edu``: the same as the ``twolink-edu`` command."""

from twolink_edu.cli import main

raise SystemExit(main())
