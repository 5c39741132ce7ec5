"""Design studies of the valve: objectives and goal attainment (:mod:`.objectives`), the
valve optimisation (:mod:`.valve_optimization`), the House of Quality
(:mod:`.sensitivity`), the rig calibration (:mod:`.calibrate`) and the paper's data
(:mod:`.paperdata`)."""
