#pragma once
// Private helpers of mesh_any.cpp and vtk_output.cpp (not installed): Eigen
// meshes <-> vtkPolyData, and .vtp reading / writing that turns VTK's error
// events into IoError.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>

#include "respira/data_io/units.h"

namespace respira::data_io::vtk_detail {

using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3>;

// Points (float64, or float32 if `float32_points`) and triangles. V and F are
// not checked here.
vtkSmartPointer<vtkPolyData> ToPolyData(const Eigen::MatrixX3d& V, const Faces& F, bool float32_points = false);

// A field-data array of strings named `name` (replacing one of that name).
void AddStringField(vtkPolyData* pd, const std::string& name, const std::vector<std::string>& values);
// The length unit of the points as the field-data string "units" ("m" or
// "mm"), which ReadMesh reads back.
void AddUnitsField(vtkPolyData* pd, LengthUnit unit);

// Points and the triangles of its polygons (fan-triangulated) and triangle
// strips (split, alternating orientation, degenerate stitches dropped);
// vertices and lines are ignored. Throws IoError(name, ...) on non-finite
// points or point ids out of range.
void FromPolyData(vtkPolyData* pd, const std::string& name, Eigen::MatrixX3d& V, Faces& F);

// Reads a VTK XML PolyData file. Throws IoError if the file is missing, is
// not VTK XML PolyData, or VTK reports an error while reading.
vtkSmartPointer<vtkPolyData> ReadVtp(const std::string& path);

// Writes a .vtp atomically (temporary file + rename): binary appended raw
// data, UInt64 headers, zlib-compressed if `compress`.
void WriteVtp(const std::string& path, vtkPolyData* pd, bool compress);

}  // namespace respira::data_io::vtk_detail
