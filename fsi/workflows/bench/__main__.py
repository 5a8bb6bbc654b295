"""python -m fsi.workflows.bench CASE SIZE THREADS STEPS [DEVICE [WALL]]: one measurement, printed as
JSON (STEPS 0: through the case's window of simulated time; DEVICE cpu or gpu; WALL dbc or mdbc)."""
import json
import sys

from fsi.workflows.bench import measure

device = sys.argv[5] if len(sys.argv) > 5 else "cpu"
wall = sys.argv[6] if len(sys.argv) > 6 else "dbc"
print(json.dumps(measure(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), device, wall)))
