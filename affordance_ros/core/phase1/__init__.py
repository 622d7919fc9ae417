"""Phase I (paper Sec. III): the innate swing-hand on a box with the palmar grasp reflex
(`exploration`: trial schedule, batch runs on the PyBullet cell, the executions dataset),
executions assembled from streamed samples (`execution_stream`, `execution_feed`), their
segmentation at touch-state changes into behaviour primitives (`discovery`), and Table I /
Figure 5 (`report`)."""
