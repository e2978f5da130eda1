# Ray actors, one per worker, each building its evaluator once (the paper's map-reduce).
name: ray
address: null            # null: start a local Ray instance for the run (on 127.0.0.1 only); auto, HOST:PORT or ray://HOST:PORT joins a cluster
num_cpus: null           # CPUs of the local instance; null: the CPU count (ignored when joining a cluster)
eval_timeout: null       # seconds; an evaluation running longer is killed and recorded as failed
connect_timeout: null    # seconds for executor.address to answer before the run is refused; null: 30
