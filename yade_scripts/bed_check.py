# -*- encoding=utf-8 -*-
"""The bed's own check on any saved bed: is it a track? (issue 25; lib/bed_check.py, analysis/bed_check.py)

Loads a settled bed saved by lib/bed.py (``bed_file``: the ``.yade.gz`` archive beside its
``.yade.gz.json`` description, e.g. one of calibration/bed/settled or tests/fixtures/smoke_bed) and
reads from its bodies: per sleeper the tilt of its base, the stones bearing on it and its speed; per
zone of the ballast (crib, under the sleepers) the coordination number, the rattler fraction and the
porosity; the share of the ballast at rest. Prints them as JSON (``--json`` style, one object) and
exits 0 when every bound of analysis/bed_check.BOUNDS is met, 4 when one is missed (each named on
stderr), 2 on a bad parameter. Writes nothing. ``make bed-check`` runs it on the shipped beds.

Run:   yade -n -x yade_scripts/bed_check.py bed_file=PATH
"""
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from lib.params import BOOKKEEPING  # noqa: E402 (needs the sys.path line above)

readParamsFromTable(
    noTableOk=True,
    bed_file="",  # a saved bed (.yade.gz) with its description (.yade.gz.json) beside it
    **BOOKKEEPING,  # yade-batch / GrainLearning bookkeeping columns (lib/params.py)
)
from yade.params import table

from lib import bed_check
from lib import params as lp

try:
    p = lp.collect(table, sys.argv[1:])
    lp.require(isinstance(p["bed_file"], str) and p["bed_file"] != "", "bed_file", "name a saved bed (.yade.gz)")
    for path in (p["bed_file"], p["bed_file"] + ".json"):
        lp.require(os.path.isfile(path), "bed_file", f"no such file: {path}")
except lp.ParameterError as exc:
    print(f"bed_check: bad parameter: {exc}", file=sys.stderr)
    sys.exit(2)

try:
    info = bed_check.load(p["bed_file"])
except (OSError, ValueError, RuntimeError) as exc:
    print(f"bed_check: cannot read the bed {p['bed_file']}: {exc}", file=sys.stderr)
    sys.exit(2)
result = bed_check.measure(info)
print(json.dumps(dict(result, bed_file=p["bed_file"]), default=float))
if not result["check"]["passed"]:
    for failure in result["check"]["failures"]:
        print(f"bed_check: {failure['what']} = {failure['value']} misses its bound {failure['bound']}",
              file=sys.stderr)
    sys.exit(4)
