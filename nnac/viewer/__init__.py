"""The Meshcat viewer: the arm live in the browser, its server process, replays and screenshots."""
