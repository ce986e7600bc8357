"""Our FMUs and models in other tools: libcosim, ecos, fmusim, fmutool, rumoca."""
