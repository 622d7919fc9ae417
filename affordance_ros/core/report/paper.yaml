# What the paper reports (Ugur, Sahin & Oztop, IROS 2012, as given in the project brief): the
# reference figures the run report and the benchmarks show beside ours. null = not
# transcribed (shown as such, never guessed).
citation: 'E. Ugur, E. Sahin, E. Oztop, "Self-discovery of motor primitives and learning grasp
  affordances", IROS 2012'
# Table I: [label, hand, initial -> final touch, what the paper says about it]
table_i:
  - [grasp, open, off->on, "palm touch, the reflex closes the hand (slow swing)"]
  - [carry, open, on->on, object held while the hand moves back]
  - [drop, open, on->off, object lost while moving back at high speed]
  - [release, open, on->off, "reflex disabled: the hand opens"]
  - [hit, open, off->onf, brief touch (fast swing)]
  - [move-hand-1, open, onf->off, moving on after a brief touch]
  - [move-hand-2, open, off->off, moving without contact]
  - [tap, clenched, off->onf, brief touch with the fist]
  - [drag-1, clenched, off->on / on->off, fist pushes the object (towards it)]
  - [drag-2, clenched, on->on / on->off, fist in contact moving back]
  - [move-hand-1, clenched, onf->off, moving on after a brief touch]
  - [move-hand-2, clenched, off->off, moving without contact]
grasp_speed_threshold: 0.22   # [m/s] slower swings grasp, faster ones hit
# Table II: per channel, [k per attempt (k_max lowered when a category is unpredictable),
# the number of accepted categories (null = none accepted)]
table_ii:
  visibility: ["2", 2]
  tactile: ["3 -> 2", 2]
  position: ["3 -> 2", 2]
  shape: [none accepted, null]
table_iii: [disappeared, grasped and disappeared, grasped, pushed]
objects: 2000 boxes, 400 cylinders, 400 spheres
n_train: 2200
n_test: 600
prediction_accuracy: null
perfect_information_gain: 0.05   # "perfect object information helps by only ~5%"
