"""labrig.store: the trial file and what is stored beside it.

layout (dataset names, schema, paths, disk checks), trial (TrialWriter and the
public face: import the trial API from here), reader (TrialReader, validate,
tracking runs, attach_calibration), tracks (TrackingRun, status codes),
catalogue (`labrig ls` / `labrig info`), importer (videos / image folders -> trial).
"""
