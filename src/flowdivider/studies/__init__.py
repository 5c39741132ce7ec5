"""Design studies of the valve.

* :mod:`.objectives` - the Sec. 4 qualities of a design and goal attainment (Eq. 15);
* :mod:`.valve_optimization` - the paper's GA and Complex-RF on those objectives;
* :mod:`.sensitivity` - the House of Quality (Table 1), implemented in :mod:`.hoq`
  (methods, evaluation, scoring, comparison with the paper, result);
* :mod:`.calibrate` - the rig parameters fitted to Table 4 with a hold-out;
* :mod:`.paperdata` - the paper's tables as data, with citations.
"""
