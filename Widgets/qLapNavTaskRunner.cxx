#include "qLapNavTaskRunner.h"

#include <QCoreApplication>
#include <QElapsedTimer>
#include <QMetaObject>
#include <QPointer>
#include <QThread>

#include <exception>
#include <thread>

struct qLapNavTaskRunner::Private
{
  bool Running = false;
  std::thread Worker;
};

qLapNavTaskRunner::qLapNavTaskRunner(QObject* parent) : QObject(parent), d(new Private) {}

qLapNavTaskRunner::~qLapNavTaskRunner()
{
  if (d->Worker.joinable())
  {
    d->Worker.join();
  }
}

bool qLapNavTaskRunner::isRunning() const
{
  return d->Running;
}

bool qLapNavTaskRunner::start(const QString& name, Work work, Done done)
{
  if (d->Running)
  {
    return false;
  }
  if (d->Worker.joinable())
  {
    d->Worker.join();
  }
  d->Running = true;
  emit this->started(name);
  QPointer<qLapNavTaskRunner> self(this);
  d->Worker = std::thread([self, name, work = std::move(work), done = std::move(done)] {
    QString error;
    auto report = [self](double fraction, const QString& stage) {
      if (self)
      {
        QMetaObject::invokeMethod(self, [self, fraction, stage] {
          if (self)
          {
            emit self->progress(fraction, stage);
          }
        }, Qt::QueuedConnection);
      }
    };
    try
    {
      work(report);
    }
    catch (const std::exception& e)
    {
      error = QString::fromUtf8(e.what());
    }
    catch (...)
    {
      error = QStringLiteral("unknown error");
    }
    if (self)
    {
      QMetaObject::invokeMethod(self, [self, name, error, done] {
        if (!self)
        {
          return;
        }
        self->d->Running = false;
        if (done)
        {
          done(error);
        }
        emit self->finished(name, error);
      }, Qt::QueuedConnection);
    }
  });
  return true;
}

bool qLapNavTaskRunner::waitForFinished(int milliseconds)
{
  QElapsedTimer timer;
  timer.start();
  while (d->Running && timer.elapsed() < milliseconds)
  {
    QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    QThread::msleep(2);
  }
  return !d->Running;
}
