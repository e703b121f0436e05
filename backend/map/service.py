"""Offline tiles: the settings read, and single tiles out of an MBTiles file (SQLite, TMS rows)."""

import sqlite3
from pathlib import Path

from backend.core.config import get_settings
from backend.core.errors import APIError, NotFound
from backend.map.schemas import MapConfig

MBTILES_ROUTE = "/api/v1/map/tiles/{z}/{x}/{y}"
MEDIA = {"png": "image/png", "jpg": "image/jpeg", "jpeg": "image/jpeg", "webp": "image/webp"}


def map_config() -> MapConfig:
    """The tile source the settings name (an MBTiles file wins over a URL), else none."""
    s = get_settings()
    if s.MAP_MBTILES:
        return MapConfig(
            tiles_url=MBTILES_ROUTE,
            tiles_source="mbtiles",
            attribution=s.MAP_TILES_ATTRIBUTION,
            max_zoom=s.MAP_TILES_MAX_ZOOM,
        )
    if s.MAP_TILES_URL:
        return MapConfig(
            tiles_url=s.MAP_TILES_URL,
            tiles_source="url",
            attribution=s.MAP_TILES_ATTRIBUTION,
            max_zoom=s.MAP_TILES_MAX_ZOOM,
        )
    return MapConfig(tiles_url=None, tiles_source="none", attribution="", max_zoom=s.MAP_TILES_MAX_ZOOM)


def _open(path: str) -> sqlite3.Connection:
    """The MBTiles file, read-only; 404 when it is not there (the setting points nowhere)."""
    if not path or not Path(path).is_file():
        raise APIError(404, "no MBTiles file is configured (UAVSIM_MAP_MBTILES)", field="tiles")
    return sqlite3.connect(f"file:{Path(path).resolve()}?mode=ro", uri=True)


def mbtiles_tile(*, z: int, x: int, y: int) -> tuple[bytes, str]:
    """The tile (z, x, y) in XYZ numbering and its media type, from the configured MBTiles; 404 if absent."""
    if x >= 2**z or y >= 2**z:  # no such tile (a 404 like any absent tile: the path is well formed)
        raise APIError(
            404, f"tile ({x}, {y}) is outside zoom level {z} (0..{2**z - 1})", field="x" if x >= 2**z else "y"
        )
    con = _open(get_settings().MAP_MBTILES)
    try:
        fmt_row = con.execute("SELECT value FROM metadata WHERE name = 'format'").fetchone()
        fmt = str(fmt_row[0]).lower() if fmt_row else "png"
        # MBTiles rows count from the south (TMS); XYZ from the north
        row = con.execute(
            "SELECT tile_data FROM tiles WHERE zoom_level = ? AND tile_column = ? AND tile_row = ?",
            (z, x, 2**z - 1 - y),
        ).fetchone()
    finally:
        con.close()
    if fmt not in MEDIA:
        raise APIError(
            422, f"the MBTiles holds {fmt!r} tiles; the map takes raster tiles (png, jpg, webp)", field="tiles"
        )
    if row is None:
        raise NotFound("tile", f"{z}/{x}/{y}", field="tile")
    return bytes(row[0]), MEDIA[fmt]
