/* A volume as VTK XML image data (.vti): its one lattice as point data, NaN outside the mesh,
 * raw little-endian floats appended after the XML (what ParaView and VTK's
 * vtkXMLImageDataReader read). */
#include "volume/volume_lattice.h"

#include "core/xml.h"
#include "supervox/atomic_file.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_volume_write_vti(const sv_volume *v, const char *path, const char *name)
{
  SV_CHECK(name && *name, SV_ERR_ARG, "%s: the array needs a name", path);
  SV_CHECK(1 == *(const unsigned char *)&(const uint16_t){1}, SV_ERR_UNSUPPORTED,
           "%s: VTK image data is written little-endian, and this machine is not", path);
  float *values = NULL, *grad = NULL;
  SV_CALL(volume_lattice(v, 1, path, &values));
  sv_status st = v->gradients ? volume_lattice(v, 3, path, &grad) : SV_OK;
  const sv_layout *l = v->layout;
  const sv_supervoxel *s0 = &l->sv[0];
  const int64_t *g = l->global_dims, n = g[0] * g[1] * g[2];
  double origin[3];
  for (int k = 0; k < 3; ++k) /* the world position of the lattice's sample 0 */
    origin[k] = s0->origin[k] - (double)s0->offset[k] * s0->spacing[k];
  char esc[1024], header[4096];
  if (st == SV_OK && !sv_xml_escape(esc, sizeof esc, name))
    st = sv_error(SV_ERR_ARG, "%s: the array name (%zu characters) is too long for the file", path, strlen(name));
  const uint64_t vbytes = sizeof(float) * (uint64_t)n, gbytes = grad ? 3 * vbytes : 0;
  int len = snprintf(header, sizeof header,
                     "<?xml version=\"1.0\"?>\n"
                     "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
                     "  <ImageData WholeExtent=\"0 %lld 0 %lld 0 %lld\" Origin=\"%.17g %.17g %.17g\" "
                     "Spacing=\"%.17g %.17g %.17g\" Direction=\"1 0 0 0 1 0 0 0 1\">\n"
                     "    <Piece Extent=\"0 %lld 0 %lld 0 %lld\">\n"
                     "      <PointData Scalars=\"%s\"%s%s%s>\n"
                     "        <DataArray type=\"Float32\" Name=\"%s\" NumberOfComponents=\"1\" format=\"appended\" "
                     "offset=\"0\"/>\n",
                     (long long)g[0] - 1, (long long)g[1] - 1, (long long)g[2] - 1, origin[0], origin[1], origin[2],
                     s0->spacing[0], s0->spacing[1], s0->spacing[2], (long long)g[0] - 1, (long long)g[1] - 1,
                     (long long)g[2] - 1, esc, grad ? " Vectors=\"" : "", grad ? esc : "", grad ? "_gradient\"" : "",
                     esc);
  if (grad && len > 0 && (size_t)len < sizeof header)
    len += snprintf(header + len, sizeof header - (size_t)len,
                    "        <DataArray type=\"Float32\" Name=\"%s_gradient\" NumberOfComponents=\"3\" "
                    "format=\"appended\" offset=\"%llu\"/>\n",
                    esc, (unsigned long long)(sizeof(uint64_t) + vbytes));
  if (len > 0 && (size_t)len < sizeof header)
    len += snprintf(header + len, sizeof header - (size_t)len,
                    "      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n"
                    "  <AppendedData encoding=\"raw\">\n   _");
  if (st == SV_OK && !(len > 0 && (size_t)len < sizeof header))
    st = sv_error(SV_ERR_ARG, "%s: the XML header does not fit (a name of %zu characters)", path, strlen(name));
  static const char tail[] = "\n  </AppendedData>\n</VTKFile>\n";
  sv_atomic_file *f = NULL;
  if (st == SV_OK)
    st = sv_atomic_open(&f, path);
  if (st == SV_OK)
    st = sv_atomic_write(f, header, (size_t)len);
  if (st == SV_OK) /* each array: its size in bytes, then its bytes */
    st = sv_atomic_write(f, &vbytes, sizeof vbytes);
  if (st == SV_OK)
    st = sv_atomic_write(f, values, (size_t)vbytes);
  if (st == SV_OK && grad)
    st = sv_atomic_write(f, &gbytes, sizeof gbytes);
  if (st == SV_OK && grad)
    st = sv_atomic_write(f, grad, (size_t)gbytes);
  if (st == SV_OK)
    st = sv_atomic_write(f, tail, sizeof tail - 1);
  if (st == SV_OK)
    st = sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  free(values);
  free(grad);
  return st;
}
