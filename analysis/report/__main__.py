"""``python3 -m analysis.report``: the report's command line (:func:`analysis.report.render.main`)."""
import sys

from analysis.report.render import main

sys.exit(main())
