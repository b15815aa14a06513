#!/usr/bin/env python3
"""Validate septet clips against docs/clip.schema.json with the third-party `jsonschema`
package:  validate_clip.py SCHEMA CLIP... ; exit 1 naming the first problem."""
import json, sys
import jsonschema

schema = json.load(open(sys.argv[1]))
validator = jsonschema.Draft202012Validator(schema)
bad = 0
for path in sys.argv[2:]:
    errors = sorted(validator.iter_errors(json.load(open(path))), key=lambda e: list(e.path))
    for e in errors[:5]:
        print(f"{path}: {'/'.join(map(str, e.path))}: {e.message}")
    bad += bool(errors)
sys.exit(1 if bad else 0)
