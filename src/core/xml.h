/* XML attribute values (private): what the writers of .vtu, .vti and .vtp share. */
#pragma once

#include <stddef.h>

/* in as an attribute value XML can carry: markup escaped, tabs and line ends as character
 * references, other control characters and invalid UTF-8 as '?'. 1 when all of it fits cap
 * (out is terminated either way). */
int sv_xml_escape(char *out, size_t cap, const char *in);
