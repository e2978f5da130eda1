# A pool of local worker processes, each building its evaluator once.
name: local
processes: null          # null: the CPU count, never more than num_workers
eval_timeout: null       # seconds; an evaluation running longer is killed and recorded as failed
start_method: null       # null: forkserver where the platform has it (POSIX), else spawn; or spawn, fork
