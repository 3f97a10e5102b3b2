"""Start the DEP Viewer: ``python main.py [A B] [--scale δ] [--pick A:i] ... [--exit]``."""
import sys

from app.launcher import main

if __name__ == "__main__":
    sys.exit(main())
