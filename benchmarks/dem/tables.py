"""Markdown tables of the DEM comparison from the JSON lines of
``time_vs_pour.py`` and ``mechanics.py``:

    python benchmarks/dem/tables.py benchmarks/dem/results/mechanics.jsonl
"""
import json
import sys

COLUMNS = [("case", "{}"), ("friction", "{:g}"), ("rolling", "{}"), ("n", "{}"),
           ("kinetic", "{:.1e}"), ("mean_disp", "{:.3f}"), ("median_disp", "{:.3f}"),
           ("max_disp", "{:.2f}"), ("movers", "{:.2%}"), ("movers_surface", "{:.0%}"),
           ("mover_rate_surface", "{:.1%}"), ("mover_rate_bulk", "{:.2%}"),
           ("fraction_btr", "{:.4f}"), ("fraction_dem", "{:.4f}"),
           ("contacts_btr", "{:.2f}"), ("contacts_dem", "{:.2f}"), ("cpu_seconds", "{:.1f}")]
HEADERS = ["case", "mu", "mu_r", "N", "KE/particle", "mean disp", "median", "max",
           "movers", "movers at surface", "surface moving", "bulk moving",
           "phi BTR", "phi DEM", "Z BTR", "Z DEM", "CPU s"]


def main(paths):
    print("| " + " | ".join(HEADERS) + " |")
    print("|" + "---|" * len(HEADERS))
    for path in paths:
        for line in open(path):
            record = json.loads(line)
            if "case" not in record:
                continue
            cells = []
            for key, form in COLUMNS:
                value = record.get(key)
                cells.append("-" if value is None else
                             ("nan" if value != value else form.format(value)))
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
