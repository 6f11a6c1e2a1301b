"""The batch machinery of the study: how many model runs are started, scheduled and checked.

- ``sweep``: a yade-batch table run on this machine or as a SLURM job array (``slurm``), every row's
  result folder checked (``/usr/bin/python3 -m lib.batch.sweep``);
- ``slots``: make study's machine-wide pool of model slots, which each yade run holds while it steps;
- ``bench``: ``make bench``'s speed figures of the models and of the sweep.

Plain Python, no yade. Apart from the model builders of :mod:`lib` so that each is a visible part: the
batch machinery may use the builders, a builder never imports it (tests/test_layout.py); the yade scripts
take a slot (``slots.hold``) before they build.
"""
