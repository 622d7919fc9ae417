"""Phase II (paper Sec. IV): the discovered grasp on boxes, cylinders and spheres
(`exploration`: trial schedule, one trial, batch runs), relation instances <effect, entity,
behaviour> (`features`: the entity vector and its channels; `dataset`: the append-only
relations.jsonl), effect categories from channel-based X-means with predictability checks
(`xmeans`, `effects`: Algorithm 2), the RBF-SVM effect predictor (`predictor`) and its model
file (`model`), and the whole learning stage with its reports (`learning`). `synthetic` makes
relation datasets with known structure for tests and demos."""
