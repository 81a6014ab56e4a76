"""``axleload calibrate``: a model calibrated on known vehicles' runs (simulated, or measured records),
its sensor layout checked first as ``POST /api/calibrations`` checks it."""
from __future__ import annotations

import sys

from core import CaseError, write_json_atomic

from .errors import InputError


def _calibration_layout(case, core_case, measured: bool) -> list[str]:
    """The sensor layout checked before a calibration, as ``POST /api/calibrations`` checks it
    (:func:`core.check_case_layout`; ``app.jobs.layout.check_calibration``): a layout that cannot work is
    a :class:`core.CaseError` naming its field (detectors some axle does not pass, stations against the
    axles), except accelerometers, which the calibration's static fit does not use: those are a warning
    that an identification with this case would be refused. Only cases whose checks need the bridge's
    modes are checked here, as by the API (``needs_modes``); the schema has checked the rest. Returns the
    warnings."""
    from core import check_case_layout, modal_model

    from .jobs.layout import CALIBRATION_ACCELEROMETERS, needs_modes

    if not needs_modes(case, measured):
        return []
    try:
        return check_case_layout(modal_model(core_case.bridge), core_case, measured=measured)
    except CaseError as exc:
        if exc.field != "identification.accelerometers":
            raise
        return [CALIBRATION_ACCELEROMETERS + exc.message]


def cmd_calibrate(args) -> int:
    """``axleload calibrate CASE [--records CSV] -o MODEL``: the calibrated model file of a case's known vehicles."""
    from core import calibrate_case
    from core import read_records

    from .cli import _to_core, load_case_file
    from .schemas import calibrated_model_document

    case = load_case_file(args.case)
    if case.identification is None:
        raise InputError(None, "identification: calibration needs an 'identification' block (stations, response, and "
                         "the model to calibrate in identification.model)")
    if case.identification.model is not None and case.identification.model.file is not None:
        raise InputError(None, "identification.model.file: calibrate a model specification, not a calibrated file")
    records = None if args.records is None else read_records(args.records)
    core_case = _to_core(case)
    for line in _calibration_layout(case, core_case, measured=records is not None):
        print(f"warning: {line}", file=sys.stderr)
    calib = calibrate_case(core_case, records=records)
    write_json_atomic(calibrated_model_document(case, calib), args.output)
    print(f"calibrated from {calib.runs} run(s) of {len(case.vehicles)} known vehicle(s)"
          + ("" if records is None else f" (records {args.records})"))
    print(f"stiffness factor {calib.stiffness_factor:.4f}, mass factor {calib.mass_factor:.4f}, damping "
          + ("not seen" if calib.damping_ratio is None else f"{100 * calib.damping_ratio:.2f} %")
          + f"; residual {calib.residual_percent:.2f} %")
    if calib.measured_frequency_hz is not None:
        print(f"first frequency: measured {calib.measured_frequency_hz:.3f} Hz, model {calib.model_frequency_hz:.3f} Hz")
    print(f"calibrated model written to {args.output} (name it in a case: "
          f"\"identification\": {{\"model\": {{\"file\": \"{args.output}\"}}}})")
    return 0
