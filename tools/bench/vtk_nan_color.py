#!/usr/bin/python3
"""What VTK's own volume mappers (ParaView's) do with NaN values and a NanColor: a 32^3 image, a
column of NaN through it, every other value one colour (blue), NanColor red; rendered by
vtkFixedPointVolumeRayCastMapper and vtkSmartVolumeMapper, the red pixels counted.

usage: xvfb-run -a /usr/bin/python3 tools/bench/vtk_nan_color.py
(VTK 9.1 here: no red pixel from either mapper; the NaN column is drawn in the map's colour.)
"""
import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy

N, SIZE = 32, 64


def main():
    im = vtk.vtkImageData()
    im.SetDimensions(N, N, N)
    im.SetSpacing(1 / (N - 1), 1 / (N - 1), 1 / (N - 1))
    z, y, x = np.mgrid[0:N, 0:N, 0:N] / (N - 1)
    v = x.astype(np.float32)
    v[(x > 0.3) & (x < 0.7) & (y > 0.3) & (y < 0.7)] = np.nan
    a = numpy_to_vtk(v.ravel(), deep=1)
    a.SetName('f')
    im.GetPointData().SetScalars(a)
    ctf = vtk.vtkColorTransferFunction()
    ctf.AddRGBPoint(0, 0, 0, 1)
    ctf.AddRGBPoint(1, 0, 0, 1)
    ctf.SetNanColor(1, 0, 0)
    otf = vtk.vtkPiecewiseFunction()
    otf.AddPoint(0, 0.2)
    otf.AddPoint(1, 0.2)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(ctf)
    prop.SetScalarOpacity(otf)
    print('VTK', vtk.vtkVersion.GetVTKVersion())
    for name, mapper in (('vtkFixedPointVolumeRayCastMapper', vtk.vtkFixedPointVolumeRayCastMapper()),
                         ('vtkSmartVolumeMapper', vtk.vtkSmartVolumeMapper())):
        mapper.SetInputData(im)
        vol = vtk.vtkVolume()
        vol.SetMapper(mapper)
        vol.SetProperty(prop)
        ren = vtk.vtkRenderer()
        ren.AddVolume(vol)
        ren.GetActiveCamera().SetPosition(0.5, 0.5, 4)  # down the NaN column
        ren.GetActiveCamera().SetFocalPoint(0.5, 0.5, 0.5)
        ren.ResetCamera()
        win = vtk.vtkRenderWindow()
        win.SetOffScreenRendering(1)
        win.AddRenderer(ren)
        win.SetSize(SIZE, SIZE)
        win.Render()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.Update()
        px = vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars()).reshape(SIZE, SIZE, -1).astype(int)
        red = int(((px[..., 0] > 2 * px[..., 2]) & (px[..., 0] > 20)).sum())
        print('%-34s NanColor (red) pixels: %d of %d; centre (in the NaN column) %s' %
              (name, red, SIZE * SIZE, px[SIZE // 2, SIZE // 2, :3].tolist()))


if __name__ == '__main__':
    main()
