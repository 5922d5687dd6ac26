"""Workbook opening and cell parsing shared by the vehicle and track readers."""

import math
import warnings
from pathlib import Path

import openpyxl


def input_file(path, what: str) -> Path:
    """`path` as a Path, or a ValueError saying which input (`what`: 'vehicle', 'track', 'tyre') is missing."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} file {path}: {'is a folder' if path.is_dir() else 'not found'}")
    return path


def output_folder(path) -> Path:
    """`path` as a folder to write into, created if missing, or a ValueError saying why it cannot be one."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{path} is a file; expected a folder (created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"{path}: cannot create the folder ({error.strerror})") from None
    return path


def open_workbook(path: str | Path) -> openpyxl.Workbook:
    """Open an .xlsx workbook with its cell values (cached formula results), fully parsed.

    The whole file is parsed here, so a truncated, corrupt or renamed (non-zip) file fails now with one message
    rather than later in a sheet.

    Raises:
      ValueError: The file is not a readable .xlsx workbook; the message names the file and the cause.
      OSError: The file does not exist or cannot be opened.
    """
    path = Path(path)
    with open(path, "rb") as handle:  # ours, so that it is closed when openpyxl fails half-way
        try:
            with warnings.catch_warnings():  # openpyxl's notes on features it drops when saving: we only read
                warnings.filterwarnings("ignore", category=UserWarning, module="openpyxl")
                return openpyxl.load_workbook(handle, data_only=True)
        except Exception as err:  # openpyxl, zipfile, zlib and XML errors: every way a file can be corrupt
            cause = (str(err).strip().splitlines() or [""])[0]
            raise ValueError(
                f"{path}: not a readable .xlsx workbook ({type(err).__name__}{': ' + cause if cause else ''})"
            ) from None


def _is_decimal_comma(text: str) -> bool:
    """Whether `text` is a number written with a decimal comma ('-3,2')."""
    try:
        float(text.strip().replace(",", "."))
    except ValueError:
        return False
    return text.count(",") == 1


def finite_number(value, where: str, expected: str = "a number") -> float:
    """A workbook cell as a finite float, or a ValueError saying where and what was expected."""
    if value is None or (isinstance(value, str) and not value.strip()):
        raise ValueError(f"{where}: expected {expected}, got a blank cell")
    if isinstance(value, bool):
        raise ValueError(f"{where}: expected {expected}, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        comma = isinstance(value, str) and _is_decimal_comma(value)
        hint = "; write the decimal point as '.' (Excel stored this number as text)" if comma else ""
        raise ValueError(f"{where}: expected {expected}, got {value!r}{hint}") from None
    if not math.isfinite(number):
        raise ValueError(f"{where}: expected {expected}, got {value!r}")
    return number
