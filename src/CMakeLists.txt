# Modules, dependencies pointing down:
# util -> geometry -> io -> nn -> frontend -> backend -> pipeline, with eval and sim beside backend.
add_subdirectory(util)
add_subdirectory(geometry)
add_subdirectory(io)
add_subdirectory(nn)
add_subdirectory(frontend)
add_subdirectory(eval)
add_subdirectory(backend)
add_subdirectory(sim)
add_subdirectory(pipeline)
