"""spvloc: 6-DoF localization of a photo in a semantic 3D building model (SPVLoc, ECCV 2024).

The Python API for inference over the C++ library (README "Python"):

    import spvloc
    loc = spvloc.Localizer("models/spvloc-mini.safetensors", scene="my_home")  # or cache=
    result = loc.localize(spvloc.read_image("photo.jpg"), fov_deg=70.0, top=3)
    result["candidates"][0]["position_m"]

`Localizer.localize` returns the object `spvloc localize --json` prints, as a dict. The work
runs in C++ without the GIL, so threads localizing with separate Localizers run in parallel.
"""
try:
    from ._core import Error, Localizer, __version__, exif_fov, read_image
except ModuleNotFoundError as e:  # the sources' python/spvloc, not the built package
    raise ImportError("spvloc._core is not built here: configure with -DSPVLOC_BUILD_PYTHON=ON, "
                      "build, and import spvloc from <build>/python (or cmake --install)") from e

__all__ = ["Error", "Localizer", "__version__", "exif_fov", "localize_file", "read_image"]


def localize_file(localizer, path, fov_deg=None, **options):
    """Localizes the photo at `path` as `spvloc localize --image` does: read upright by its EXIF
    orientation, with `fov_deg` or else the FoV of its EXIF focal length (Error without one).
    Other keyword arguments go to `Localizer.localize`."""
    image = read_image(str(path))
    if fov_deg is not None:
        return localizer.localize(image, fov_deg, **options)
    exif = exif_fov(str(path))
    if exif is None:
        raise Error(f"{path}: no FoV: give fov_deg; the photo has no EXIF "
                    "FocalLengthIn35mmFilm, nor FocalLength with FocalPlaneXResolution")
    return localizer.localize(image, exif[0], fov_source=exif[1], **options)
