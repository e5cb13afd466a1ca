"""``python -m nonholo_ctrl.cli``: the ``nonholo-ctrl`` command."""

from nonholo_ctrl.cli import main

raise SystemExit(main())
