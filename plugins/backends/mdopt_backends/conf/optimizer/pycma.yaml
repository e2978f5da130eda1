# Hansen's reference CMA-ES (the cma package), bounded to the unit box by its own bound handling.
backend: pycma
name: CMA              # the backend's one optimiser
popsize: null          # null: cma's own (4 + 3 ln d); an integer sets it
sigma0: null           # null: the backend's default initial step in the unit box; a number sets it
options: {}            # other cma options, e.g. +optimizer.options.CMA_diagonal=true; BoundaryHandler by name: BoundTransform (cma's default) or BoundPenalty
