"""The REST gateway: FastAPI on uvicorn between people or fleet systems and the bus."""
