"""python -m fsi.workflows.bench CASE SIZE THREADS STEPS: one measurement, printed as JSON."""
import json
import sys

from fsi.workflows.bench import measure

print(json.dumps(measure(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))))
