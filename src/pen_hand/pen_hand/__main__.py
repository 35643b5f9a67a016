"""``python -m pen_hand`` is ``pen-hand``."""

import sys

from pen_hand.cli import main

sys.exit(main())
