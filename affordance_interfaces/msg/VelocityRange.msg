# A speed interval [m/s]: the first-to-third quartile range of a primitive's hand speeds.
float64 low
float64 high
