#!/usr/bin/python3
"""Validates JSON documents against rcgain's schemas (data/schema/), resolving their $refs.

    tools/validate_schemas.py SCHEMA_NAME FILE [FILE ...]     e.g. certificate out/cert.json
Exit 0 when every file validates, 1 otherwise (each error printed).
"""
import json
import pathlib
import sys

import jsonschema
from jsonschema import validators

SCHEMA_DIR = pathlib.Path(__file__).resolve().parent.parent / "data" / "schema"


def validator(name):
    store = {}
    for p in SCHEMA_DIR.glob("*.schema.json"):
        s = json.loads(p.read_text())
        store[s["$id"]] = s
    schema = store[f"urn:rcgain:schema:{name}"]
    resolver = jsonschema.RefResolver(base_uri=schema["$id"], referrer=schema, store=store)
    cls = validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema, resolver=resolver)


def main(argv):
    if len(argv) < 3:
        sys.stderr.write(__doc__)
        return 2
    v = validator(argv[1])
    bad = 0
    for f in argv[2:]:
        errors = sorted(v.iter_errors(json.loads(pathlib.Path(f).read_text())), key=lambda e: list(e.path))
        for e in errors:
            print(f"{f}: /{'/'.join(map(str, e.path))}: {e.message}")
        bad += bool(errors)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
