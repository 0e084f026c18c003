#pragma once
// The project schema and its migrations. Versions are kept in PRAGMA user_version and applied in
// order, each in its own transaction. PRAGMA application_id marks the file as a ReefSearch project.

#include <string>

namespace reef {

class Database;

constexpr int kSchemaVersion = 5;          // the newest version this build writes and reads
constexpr int kApplicationId = 0x52454546;  // 'REEF'

// Creates the schema in an empty database (application id, all migrations).
void initializeSchema(Database& db);
// Checks that `db` is a ReefSearch project this build can read: the application id is ours and
// user_version <= kSchemaVersion. Throws reef::Error with a clear message otherwise (nothing changed).
int checkSchema(Database& db);
// Brings an older project up to kSchemaVersion (no-op when current). Call checkSchema() first.
void migrate(Database& db);
// Applies migrations up to `version` only (for tests of the migration path).
void migrateTo(Database& db, int version);

}  // namespace reef
