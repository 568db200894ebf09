import sys

from gripforce.cli import main

sys.exit(main())
