"""YADE-side model-building library of the ballast-bed study.

Modules that only need numpy (``params``, ``gradation``, ``shapes``) import
without YADE so they can be tested on a plain /usr/bin/python3; the modules that
build and run models (``bonds``, ``specimen``, ``runner``, ``results``) are
imported from scripts run by ``yade``. The batch machinery that starts and checks many runs (the sweep
runner, SLURM, make study's slots, the bench) is the subpackage :mod:`lib.batch`.
"""
