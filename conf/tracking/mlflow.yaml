# MLflow tracking: one MLflow run per optimisation.
name: mlflow
uri: null                # null: sqlite:///mlflow.db in the launch directory; or a server, http://host:5000
experiment: null         # null: the system's name; sweep jobs share it
connect_timeout: null    # seconds for a tracking server to answer before the run is refused; null: 10
