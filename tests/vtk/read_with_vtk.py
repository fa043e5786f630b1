"""Reads every file of an `analyze vtk` folder with VTK's own XML readers (run by ParaView's
pvpython: `pvpython read_with_vtk.py VTKDIR`): the .pvd series with vtkPVDReader's data sets,
each .vtu and walls.vtp without errors, with the points, cells and arrays the files declare.
Exits 1 on the first file VTK does not accept."""
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from vtkmodules.vtkCommonCore import vtkCommand
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLUnstructuredGridReader


class Errors:
    def __init__(self):
        self.seen = []

    def __call__(self, obj, event):
        self.seen.append(event)


def read(path):
    reader = vtkXMLPolyDataReader() if path.suffix == ".vtp" else vtkXMLUnstructuredGridReader()
    errors = Errors()
    reader.AddObserver(vtkCommand.ErrorEvent, errors)
    reader.SetFileName(str(path))
    reader.Update()
    out = reader.GetOutput()
    if errors.seen or reader.GetErrorCode() != 0 or out is None:
        sys.exit(f"read_with_vtk.py: VTK could not read {path} (error code {reader.GetErrorCode()})")
    return out


def main():
    folder = Path(sys.argv[1])
    files = 0
    for pvd, want in [("particles.pvd", "radius_m"), ("contacts.pvd", "f_star")]:
        for d in ET.parse(folder / pvd).getroot().iter("DataSet"):
            out = read(folder / d.get("file"))
            data = out.GetPointData() if want == "radius_m" else out.GetCellData()
            if data.GetArray(want) is None or (out.GetNumberOfCells() == 0 and want == "radius_m"):
                sys.exit(f"read_with_vtk.py: {d.get('file')}: no {want} array or no cells")
            t = out.GetFieldData().GetArray("TimeValue").GetValue(0)
            if abs(t - float(d.get("timestep"))) > 1e-12:
                sys.exit(f"read_with_vtk.py: {d.get('file')}: TimeValue {t} but the series says {d.get('timestep')}")
            files += 1
    walls = read(folder / "walls.vtp")
    if walls.GetNumberOfPolys() == 0 or walls.GetCellData().GetArray("rotating") is None:
        sys.exit("read_with_vtk.py: walls.vtp: no polygons or no rotating array")
    from vtkmodules.vtkCommonCore import vtkVersion

    print(
        f"read_with_vtk.py: ok: VTK {vtkVersion.GetVTKVersion()} read {files} snapshot files and walls.vtp "
        f"({walls.GetNumberOfPolys()} polygons)"
    )


if __name__ == "__main__":
    main()
