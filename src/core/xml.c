/* XML attribute values (core/xml.h). */
#include "core/xml.h"

#include <string.h>

/* Length of the valid UTF-8 sequence at s, or 0. */
static int utf8_length(const unsigned char *s)
{
  int n = s[0] < 0x80 ? 1 : (s[0] >> 5) == 6 ? 2 : (s[0] >> 4) == 14 ? 3 : (s[0] >> 3) == 30 ? 4 : 0;
  for (int i = 1; i < n; ++i)
    if ((s[i] >> 6) != 2)
      return 0;
  return n;
}

int sv_xml_escape(char *out, size_t cap, const char *in)
{
  const unsigned char *s = (const unsigned char *)in;
  size_t n = 0;
  while (*s && n + 8 < cap) {
    const char *r = *s == '&' ? "&amp;" : *s == '<' ? "&lt;" : *s == '>' ? "&gt;" : *s == '"' ? "&quot;"
                    : *s == '\t' ? "&#9;" : *s == '\n' ? "&#10;" : *s == '\r' ? "&#13;" : NULL;
    if (r) {
      memcpy(out + n, r, strlen(r));
      n += strlen(r);
      ++s;
      continue;
    }
    const int len = *s < 0x20 ? 0 : utf8_length(s);
    if (len == 0) {
      out[n++] = '?';
      ++s;
      continue;
    }
    memcpy(out + n, s, (size_t)len);
    n += (size_t)len;
    s += len;
  }
  out[n] = '\0';
  return *s == '\0';
}
