/* CONVMOTION_API marks what libconvmotion.so exports. The library is compiled with
 * -fvisibility=hidden, so everything not marked (the engine internals in src/) stays out of
 * the shared library's dynamic symbol table: consumers cannot bind to internals, and the
 * ABI to keep stable is exactly what the public headers declare. The static library is
 * built from the same objects; the attribute is harmless there.
 *
 * Only GCC and Clang on ELF platforms are built and tested. */
#ifndef CONVMOTION_EXPORT_H
#define CONVMOTION_EXPORT_H

#if defined(__GNUC__) || defined(__clang__)
#define CONVMOTION_API __attribute__((visibility("default")))
#else
#define CONVMOTION_API
#endif

#endif /* CONVMOTION_EXPORT_H */
